// Typed records: a percept or a command as a struct with named fields, stored on the blackboard
// as one value (fb::Input<T>/fb::Output<T> of such a struct; see fb/component.hpp).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <vector>

namespace fb {

// A percept as one typed record: a struct of bool, integer and double fields, stored as one
// vector value (written in one write, so a reader sees all of it from the same frame), shown by
// field by the tools (the contract names them). Inside the struct: FB_RECORD(x, y, seen).
#define FB_RECORD(...)                                                                             \
  static constexpr std::string_view fb_record_fields = #__VA_ARGS__;                               \
  auto fb_tie() {                                                                                  \
    return std::tie(__VA_ARGS__);                                                                  \
  }                                                                                                \
  auto fb_tie() const {                                                                            \
    return std::tie(__VA_ARGS__);                                                                  \
  }

template <class T>
concept Record = requires(const T &r) {
  T::fb_record_fields;
  r.fb_tie();
};

std::vector<std::string> record_fields(std::string_view list); // "x, y, n" -> {x, y, n}

template <Record T> std::vector<double> to_vector(const T &r) {
  std::vector<double> v;
  std::apply([&](const auto &...f) { (v.push_back(double(f)), ...); }, r.fb_tie());
  return v;
}
// False (r untouched) when v has fewer values than T has fields.
template <Record T> bool from_vector(const std::vector<double> &v, T &r) {
  if (v.size() < std::tuple_size_v<decltype(r.fb_tie())>)
    return false;
  std::size_t i = 0;
  std::apply(
      [&](auto &...f) { ((f = static_cast<std::remove_reference_t<decltype(f)>>(v[i++])), ...); },
      r.fb_tie());
  return true;
}

} // namespace fb
