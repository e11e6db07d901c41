// What every fbctl verb shares, local or remote: errors as exit statuses, the run's options,
// parsing values from the command line, and the output (text and --json) of samples and
// components.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "fb/activation.hpp"
#include "fb/codec/json.hpp"
#include "fb/os.hpp"
#include "fb/types.hpp"

namespace fb::cli {

// A verb that cannot go on throws Fail; main prints its one line and exits with code.
// Exit status: 0 ok, 1 usage or malformed input, 2 not found, 3 refused, 4 no daemon, 5 timeout.
struct Fail {
  int code;
  std::string msg;
};
[[noreturn]] void fail(int code, const std::string &msg);
[[noreturn]] void fail(const Error &e);
void check(const Status &s);

// The options of this run that every verb may need.
struct Context {
  std::string bb;    // the blackboard's name
  bool json = false; // --json
  bool remote = false;
  std::uint32_t domain = 0; // --remote: DDS domain
  bool loopback = false;    // --remote: the shipped loopback configuration
  std::string security;     // --remote: a member's folder from scripts/dds-security
};
Context &ctx();

bool parse_double(const std::string &s, double &d);
bool parse_int(const std::string &s, std::int64_t &i);
// s as a value of type t; fails (exit 1) naming `what` and what was expected.
Value parse_as(const std::string &what, const std::string &s, Type t);
// The type a new variable gets from its first value: bool, int, double, vector ('[...]'), string.
Type infer(const std::string &s);

using codec::to_json;
std::string abridged(const Value &v, std::size_t n = 40);
nlohmann::json sample_json(const Sample &s);
void out_json(const nlohmann::json &j);
// get's output: bare values, --long with metadata, --json (one object for one name).
void print_samples(const std::vector<Sample> &ss, bool lng);
// One line of watch (or one JSON object with --json), flushed.
void print_watch_line(const Sample &s);

using codec::shown_state;
// stat(k): the component's Name/stats/k as JSON, or null where stats are not at hand (remote).
nlohmann::json comp_json(const ComponentInfo &c,
                         const std::function<nlohmann::json(const char *)> &stat = {});
// The activation tree: operators, then who activated whom (or --json: the components).
void show_tree(const std::vector<ComponentInfo> &cs);

} // namespace fb::cli
