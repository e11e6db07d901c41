// fbd's logic as a library (iceoryx builds RouDi the same way): the daemon that owns one
// shared-memory blackboard. It creates the segment, watches every attached process (pidfd: a
// death is seen at once) and reclaims what a dead one held, marks hung ones and sets their
// actuators safe, publishes its own health under sys/, and removes the segment on SIGINT/SIGTERM.
#pragma once

#include <csignal>
#include <cstdint>
#include <string>
#include <vector>

#include "fb/log.hpp"

namespace fb {

struct DaemonOptions {
  std::string name;               // the blackboard's name (validate_blackboard_name)
  std::uint32_t capacity = 1024;  // user variables
  std::vector<std::string> pools; // "SIZE:COUNT", SIZE in bytes or with K/M; empty: 4K:64 1M:16
  std::string mode = "0660";      // the segment's permissions, octal
  bool external_clock = false;    // the clock is stepped by a simulator (fb-sim --lockstep)
  // Attachments one process may hold at once (fbd --max-attach-per-process; 0: no limit).
  std::uint32_t max_attach_per_process = 16;
  // Lines below it are not logged (fbd --log-level); the rest go to stderr and the log ring.
  LogLevel log_level = LogLevel::info;
};

// Runs an fbd until one of daemon_signals(). The caller blocks them first (before anything else,
// so none that arrives during set-up is lost: the segment is always removed). Bad options,
// a live fbd of the same name or a segment that cannot be created: one line on stderr and 1.
// Otherwise 0 once the segment is removed.
int run_daemon(const DaemonOptions &o);
// The signals that shut fbd down cleanly (the segment removed, every waiter woken): SIGINT,
// SIGTERM, SIGHUP (its terminal closed) and SIGQUIT. Its main blocks them before anything else;
// run_daemon takes them from a signalfd.
sigset_t daemon_signals();

} // namespace fb
