#include "fb/codec/json.hpp"

#include <cmath>
#include <cstdlib>

namespace fb::codec {

namespace {

json number_or_null(double d) {
  return std::isfinite(d) ? json(d) : json(nullptr);
}

// A JSON number (or null: NaN, or a numeric string) as a double; false if it is none.
bool number_of(const json &j, double &d) {
  if (j.is_number())
    return d = j.get<double>(), true;
  if (j.is_null())
    return d = NAN, true;
  if (!j.is_string())
    return false;
  const std::string &s = j.get_ref<const std::string &>();
  char *end = nullptr;
  d = std::strtod(s.c_str(), &end);
  return !s.empty() && end && !*end;
}

Error bad(const json &j, const std::string &where, const std::string &expected) {
  return Error{Errc::invalid_argument,
               where + ": expected " + expected + ", got " + dump(j).substr(0, 60)};
}

} // namespace

json to_json(const Value &v) {
  if (auto *b = std::get_if<bool>(&v))
    return *b;
  if (auto *i = std::get_if<std::int64_t>(&v))
    return *i;
  if (auto *d = std::get_if<double>(&v))
    return number_or_null(*d);
  if (auto *s = std::get_if<std::string>(&v))
    return *s;
  if (auto *vec = std::get_if<std::vector<double>>(&v)) {
    json a = json::array();
    for (double d : *vec)
      a.push_back(number_or_null(d));
    return a;
  }
  if (auto *b = std::get_if<BlobRef>(&v))
    return json{{"blob_bytes", b->size}};
  return nullptr;
}

Result<Value> from_json(const json &j, Type t, const std::string &where) {
  double d = 0;
  switch (t) {
  case Type::boolean:
    if (j.is_boolean())
      return Value{j.get<bool>()};
    if (j.is_number() && (j.get<double>() == 0 || j.get<double>() == 1))
      return Value{j.get<double>() == 1};
    return bad(j, where, "true or false");
  case Type::int64:
    if (j.is_number_integer())
      return Value{j.get<std::int64_t>()};
    if (!j.is_null() && number_of(j, d) && std::nearbyint(d) == d && std::fabs(d) < 9.2e18)
      return Value{std::int64_t(d)};
    return bad(j, where, "an integer");
  case Type::float64:
    if (!number_of(j, d))
      return bad(j, where, "a number");
    return Value{d};
  case Type::string:
    if (!j.is_string() || j.get_ref<const std::string &>().size() > kMaxStringLen)
      return bad(j, where, "a string of at most " + std::to_string(kMaxStringLen) + " bytes");
    return Value{j.get<std::string>()};
  case Type::vector: {
    if (!j.is_array() || j.size() > kMaxVectorLen)
      return bad(j, where, "an array of at most " + std::to_string(kMaxVectorLen) + " numbers");
    std::vector<double> out;
    for (auto &e : j) {
      if (!e.is_number() && !e.is_null())
        return bad(j, where, "an array of numbers");
      out.push_back(e.is_null() ? NAN : e.get<double>());
    }
    return Value{std::move(out)};
  }
  default:
    return bad(j, where, "a bool, int, double, string or vector value (blobs are not set)");
  }
}

const char *shown_state(const ComponentInfo &c) {
  return c.hung ? "hung" : state_name(c.state);
}

json to_json(const ComponentInfo &c) {
  json holders = json::array(), params = json::array();
  for (auto &h : c.holders)
    holders.push_back({{"name", h.name}, {"component", h.component}});
  for (auto &p : c.params)
    params.push_back(to_json(p));
  return {{"name", c.name},
          {"state", state_name(c.state)},
          {"shown_state", shown_state(c)},
          {"pid", c.pid},
          {"alive", c.alive},
          {"hung", c.hung},
          {"freq_hz", c.freq_hz},
          {"actuators", c.actuators},
          {"holders", holders},
          {"activations", c.activations},
          {"params", params}};
}

std::string dump(const json &j, int indent) {
  return j.dump(indent, ' ', false, json::error_handler_t::replace);
}

} // namespace fb::codec
