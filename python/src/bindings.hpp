// The parts of the followball Python module (module.cpp puts them together).
#pragma once

#include <memory>
#include <optional>
#include <pybind11/pybind11.h>

#include "fb/blackboard.hpp"

namespace fb::py {

// followball.Blackboard: an attachment of its own (followball.attach), or a component's, which
// its runtime owns while the component runs (Component.bb).
class Board {
public:
  explicit Board(Blackboard bb) : own_(std::move(bb)), bb_(&*own_) {}
  explicit Board(Blackboard *borrowed) : bb_(borrowed) {}
  Blackboard &bb() { return *bb_; }

private:
  std::optional<Blackboard> own_;
  Blackboard *bb_;
};

void bind_blackboard(pybind11::module_ &m);
void bind_components(pybind11::module_ &m);
void bind_nao(pybind11::module_ &m);

} // namespace fb::py
