// The one JSON codec of the tools (fbctl, fb-record, fb-web, fb-bridge's peers' views): a
// blackboard value to JSON and back, a component's registry entry to JSON, and a dump that never
// throws. One field set everywhere: a field fbctl shows is the field the page and the recording
// show, under the same name.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "fb/activation.hpp"
#include "fb/result.hpp"
#include "fb/types.hpp"

namespace fb::codec {

using json = nlohmann::json;

// bool, int64 and string as themselves; a double or a vector element that is not finite as null
// (JSON has no NaN); a blob as {"blob_bytes": size}; no value (never written) as null.
json to_json(const Value &v);

// A JSON value as the type t (a variable's or a parameter's). where names it in the error, which
// is one line: "<where>: expected <what the type takes>, got <the value, abridged>".
// Lenient where a writer of another language is: a bool from 0/1, an integer from a whole
// double, a double from null (NaN: to_json's own output) or from a numeric string (older fbctl
// dumps). A string at most kMaxStringLen bytes, a vector at most kMaxVectorLen numbers.
Result<Value> from_json(const json &j, Type t, const std::string &where);

// A parameter's declaration: {name, type, default, min, max, doc}. Inline and in either JSON
// flavour: the runtime writes contracts (ordered_json, name first) with it, header-only.
template <class J = json> J to_json(const ParamSpec &p) {
  return J{{"name", p.name},   {"type", type_name(p.type)},
           {"default", p.def}, {"min", p.min},
           {"max", p.max},     {"doc", p.doc}};
}

// A hung component is still active in the registry; what a person must see is that it hangs.
const char *shown_state(const ComponentInfo &c);

// The registry's view of one component: name, state (the registry's), shown_state, pid, alive,
// hung, freq_hz, actuators, holders [{name, component}], activations, params [{name, type,
// default, min, max, doc}]. Statistics and contracts are variables: callers that read them add
// them.
json to_json(const ComponentInfo &c);

// Text for any json, never throwing: a string that is not UTF-8 (a blackboard string may be any
// bytes) is written with U+FFFD where it is not. indent -1: one line.
std::string dump(const json &j, int indent = -1);

} // namespace fb::codec
