// The Component base class: its parameters and ports by name, the typed members' bindings, and
// the verbs on its children.
#include "runtime.hpp"

namespace fb {

namespace {

std::string num(double d) {
  return to_string(Value{d});
}

} // namespace

Result<double> Component::param(std::string_view p) const {
  for (auto &[n, h] : params_)
    if (n == p) {
      auto r = bb_->read_as<double>(h);
      if (!r)
        return r.error();
      return r->value;
    }
  return Error{Errc::not_found,
               "'" + std::string(p) + "' is not a parameter of " + name() + " (see its contract)"};
}

Result<Handle> Component::port(std::string_view var) const {
  std::string f = full(name(), std::string(var));
  for (auto &[n, h] : ports_)
    if (n == f)
      return h;
  return Error{Errc::not_found,
               "'" + std::string(var) + "' is not a port of " + name() + " (see its contract)"};
}

namespace detail {

Binding::Binding(Component *c, Kind k, std::string name, Type t)
    : c_(c), kind_(k), name_(std::move(name)), type_(t) {
  c->bindings_.push_back(this);
}

Status Binding::check_age(std::uint64_t seq, std::uint64_t stamp_ns, double max_age_s,
                          double &age_s) const {
  std::uint64_t now = c_->bb().now_ns();
  age_s = double(now - std::min(now, stamp_ns)) / 1e9;
  if (seq == 0) // the name is looked up for the message only, never on the read path
    return {Errc::not_found, "input '" + c_->bb().name(h_) + "' was never written"};
  if (age_s > max_age_s)
    return {Errc::timeout, "input '" + c_->bb().name(h_) + "' is " + num(age_s) +
                               " s old (at most " + num(max_age_s) + " s)"};
  return {};
}

void Binding::count_write(const Status &st) const {
  if (!st)
    ++c_->write_errors_;
}

} // namespace detail

Status Component::activate(std::string_view child, const Settings &s) {
  return fb::activate(*bb_, child, name(), false, s);
}
Status Component::deactivate(std::string_view child) {
  return fb::deactivate(*bb_, child, name(), false);
}
Status Component::modulate(std::string_view child, const Settings &s) {
  return fb::modulate(*bb_, child, s);
}
Status Component::connect(std::string_view src, std::string_view dst, double gain, double offset) {
  return bb_->connect(src, dst, gain, offset);
}

} // namespace fb
