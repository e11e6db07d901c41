// fbctl on a blackboard's shared memory: the local Target (target.hpp).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "fb/activation.hpp"
#include "fb/blackboard.hpp"

namespace fb::cli {

// ctx().bb, attached on first use (a failure is a Fail, exit 4 for a missing fbd).
Blackboard &bb();
// Runs a monitor (watch, tree --watch) and, each time it ends because fbd went away (exit 4),
// waits for an fbd of the same name to come back (said on stderr) and runs it again there.
void surviving_fbd(const std::function<void()> &monitor);

// An error about NAME; a not_found one ends with the nearest variable the blackboard has.
[[noreturn]] void fail_name(const Error &e, const std::string &name);
void check_name(const Status &s, const std::string &name);

void cmd_ls(const std::string &glob, bool lng);
void cmd_get(const std::vector<std::string> &names, bool lng, const std::string &png);
void cmd_set(const std::string &name, const std::string &value, const std::string &type, bool force,
             bool declare);
void cmd_watch(const std::vector<std::string> &names, double hz, int count);
void cmd_hz(const std::string &name, int window, double duration);
void cmd_wait(const std::string &name, const std::string &until, double timeout);
void cmd_links();
void cmd_dump(const std::string &glob);
void cmd_load(const std::string &file);

void cmd_ps();
void cmd_tree(bool watch);
void cmd_order();
void cmd_info(const std::string &name);
// PARAM=VALUE settings typed by the component's contract; freq 0 keeps the frequency.
Settings parse_settings(const std::string &comp, const std::vector<std::string> &kvs, double freq);
void cmd_daemon();
// The log's lines from NAME (a glob; empty: all) at level or above; count 0: no limit.
void cmd_log(const std::string &name, const std::string &level, bool follow, int count);

} // namespace fb::cli
