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

std::string Component::resolve(std::string_view n) const {
  return n.substr(0, 2) == "./" ? full(name(), std::string(n)) : remapped(n, remap_);
}

Result<Remap> parse_remap(std::string_view s) {
  auto eq = s.find('=');
  Remap r;
  if (eq != std::string_view::npos)
    r = {std::string(s.substr(0, eq)), std::string(s.substr(eq + 1))};
  if (eq == std::string_view::npos || !validate_name(r.from) || !validate_name(r.to))
    return Error{Errc::invalid_argument,
                 "--remap '" + printable(s) +
                     "': expected FROM=TO, two names of [A-Za-z0-9_.-] "
                     "parts joined by '/' (Turn=Turn2, HeadYaw=nao2/HeadYaw)"};
  return r;
}

std::string remapped(std::string_view n, const std::vector<Remap> &rules) {
  const Remap *best = nullptr;
  for (auto &r : rules)
    if (n.substr(0, r.from.size()) == r.from &&
        (n.size() == r.from.size() || n[r.from.size()] == '/') &&
        (!best || r.from.size() > best->from.size()))
      best = &r;
  return best ? best->to + std::string(n.substr(best->from.size())) : std::string(n);
}

Result<Handle> Component::port(std::string_view var) const {
  std::string f = resolve(var);
  for (auto &[n, h] : ports_)
    if (n == f)
      return h;
  return Error{Errc::not_found,
               "'" + std::string(var) + "' is not a port of " + name() + " (see its contract)"};
}

namespace detail {

Binding::Binding(Component *c, Kind k, std::string name, Type t, Decl d)
    : c_(c), kind_(k), name_(std::move(name)), type_(t), decl_(std::move(d)) {
  c->bindings_.push_back(this);
}

Error Binding::not_a_record(std::size_t got) const {
  return {Errc::type_mismatch, "input '" + c_->bb().name(h_) + "' holds " + std::to_string(got) +
                                   " values, not a record of its " +
                                   std::to_string(decl_.fields.size()) + " fields"};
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

std::vector<std::string> record_fields(std::string_view list) {
  std::vector<std::string> out;
  while (!list.empty()) {
    auto comma = list.find(',');
    std::string_view f = list.substr(0, comma);
    while (!f.empty() && f.front() == ' ')
      f.remove_prefix(1);
    while (!f.empty() && f.back() == ' ')
      f.remove_suffix(1);
    out.emplace_back(f);
    list = comma == std::string_view::npos ? std::string_view{} : list.substr(comma + 1);
  }
  return out;
}

Status Component::activate(std::string_view child, const Settings &s) {
  return fb::activate(*bb_, resolve(child), name(), false, s);
}
Status Component::deactivate(std::string_view child) {
  return fb::deactivate(*bb_, resolve(child), name(), false);
}
Status Component::modulate(std::string_view child, const Settings &s) {
  return fb::modulate(*bb_, resolve(child), s);
}
Status Component::connect(std::string_view src, std::string_view dst, double gain, double offset) {
  return bb_->connect(resolve(src), resolve(dst), gain, offset);
}
Status Component::disconnect(std::string_view dst) {
  return bb_->disconnect(resolve(dst));
}

} // namespace fb
