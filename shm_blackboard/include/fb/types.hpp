// The value types a variable can hold, their limits, and the variable-name rule.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "fb/result.hpp"

namespace fb {

enum class Type : std::uint8_t { none = 0, boolean, int64, float64, string, vector, blob };

const char *type_name(Type t);
// Parses "bool", "int", "double", "string", "vector", "blob" (and the long spellings).
Result<Type> parse_type(std::string_view s);

inline constexpr std::size_t kMaxNameLen = 63;    // Part/part, bytes
inline constexpr std::size_t kMaxStringLen = 255; // bytes
inline constexpr std::size_t kMaxVectorLen = 64;  // doubles
inline constexpr int kMaxProcesses = 128;         // attached at once (registry slots)
// Of those, the last ones only operator tools (fbctl) may take: a process that fills every other
// slot cannot lock the operator out of deactivate, set --force or get.
inline constexpr int kOperatorSlots = 8;

// 1-63 chars of [A-Za-z0-9_.-] and '/', no empty part: "BallPerception/x", "Motion/Synchro".
// s with every byte outside printable ASCII as \xHH: for bytes that came from someone else
// (a file, a network peer) before they reach a terminal or a log.
std::string printable(std::string_view s);

constexpr bool name_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '.' || c == '-' || c == '/';
}

// What is wrong with a name (nullptr: nothing), usable at compile time: fb::Name checks the
// names a component's typed members are given with it, validate_name() every name at run time.
constexpr const char *name_problem(std::string_view name) {
  if (name.empty())
    return "empty";
  if (name.size() > kMaxNameLen)
    return "longer than 63 chars";
  char prev = '/'; // a leading '/' is an empty first part
  for (char c : name) {
    if (!name_char(c))
      return "character";
    if (c == '/' && prev == '/')
      return "empty part";
    prev = c;
  }
  return prev == '/' ? "empty part" : nullptr;
}

Status validate_name(std::string_view name);

// Refers to one declared variable; a removed (even if re-declared) variable invalidates it.
struct Handle {
  std::uint32_t index = UINT32_MAX;
  std::uint32_t gen = 0;
  bool valid() const { return index != UINT32_MAX; }
  friend bool operator==(const Handle &, const Handle &) = default;
};

// A blob's value as a reader sees it: which chunk, not its bytes (see blob.hpp for views).
struct BlobRef {
  std::uint32_t size = 0; // payload bytes published
  std::uint32_t chunk = 0;
};

using Value = std::variant<std::monostate, bool, std::int64_t, double, std::string,
                           std::vector<double>, BlobRef>;

Type type_of(const Value &v);
// Renders a value for people and scripts: vectors as JSON arrays, strings bare.
std::string to_string(const Value &v);

// One consistent read of a variable: value and metadata from the same write.
struct Sample {
  std::string name;
  Type type = Type::none;
  Value value;
  std::uint64_t seq = 0;      // +1 per write; 0 = declared, never written
  std::uint64_t stamp_ns = 0; // blackboard clock at the write
  std::int32_t writer_pid = 0;
  std::string writer; // writer's process name, "" if unknown
};

} // namespace fb
