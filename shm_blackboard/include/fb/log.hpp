// The blackboard's log: one bounded ring of lines in the segment that every attached process
// writes and any may read (fbctl log, fb-web's console, fb-record's foxglove.Log channel). A
// writer never waits and never fails: a line takes the next of kLogSlots slots, overwriting the
// oldest, so nothing can fill the segment; a reader that falls behind is told how many lines it
// lost. A writer killed or frozen in the middle of a line costs that one line (skipped by readers
// after kLogStallMs), never the ring. The text of a slot is bounded (kLogTextBytes; longer lines
// end in "..."); components and tools write through fb/logging.hpp (levels, formatting, the
// rate limit, stderr), which calls Blackboard::log.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "fb/blackboard.hpp"

namespace fb {

// foxglove.Log's level numbers, so a recording and the live endpoint carry them unchanged.
enum class LogLevel : std::uint8_t { debug = 1, info = 2, warn = 3, error = 4, fatal = 5 };

inline constexpr std::uint32_t kLogSlots = 1024;
inline constexpr std::size_t kLogNameBytes = 32;  // the writer's name: 31 chars kept
inline constexpr std::size_t kLogTextBytes = 184; // the text: 184 bytes kept
inline constexpr int kLogStallMs = 100;           // an unfinished line is skipped after this

// "debug", "info", "warn", "error", "fatal".
std::string_view level_name(LogLevel l);
// The name (any case; "warning" too) or its number 1-5; nullopt for anything else.
std::optional<LogLevel> parse_level(std::string_view s);

struct LogLine {
  std::uint64_t seq = 0;    // 0, 1, 2, ... per blackboard: gaps are lost lines
  std::int64_t wall_ns = 0; // CLOCK_REALTIME at the write (what a person reads)
  std::uint64_t bb_ns = 0;  // the blackboard clock at the write (what a recording lines up on)
  std::int32_t pid = 0;
  LogLevel level = LogLevel::info;
  std::string name, text;
};

// The one text form of a line, on stderr and in fbctl log: `18:30:01.123 WARN  Head: text\n`
// (local time of wall_ns; control characters in name and text as \xHH).
std::string format_line(const LogLine &l);
// wall_ns now (CLOCK_REALTIME).
std::int64_t wall_clock_ns();

// Reads the ring in order from the oldest line it holds (or from its end: tail), without
// blocking any writer. Not thread-safe; one per reading thread.
class LogReader {
public:
  enum class From : std::uint8_t { oldest, end };
  // It keeps the segment mapped: bb may go first.
  explicit LogReader(const Blackboard &bb, From from = From::oldest);
  // Every complete line from the cursor on; the cursor moves past them. A line still being
  // written ends the batch (read again later), unless it has been so for kLogStallMs: then it
  // counts as lost, as do lines overwritten before they were read.
  std::vector<LogLine> poll();
  // Until a line past the cursor is written, the deadline passes, or the blackboard is gone
  // (its error). A pending line already there returns at once.
  Status wait(Deadline deadline);
  std::uint64_t lost() const { return lost_; }
  std::uint64_t cursor() const { return cursor_; }

private:
  std::shared_ptr<detail::Shared> s_;
  std::uint64_t cursor_ = 0, lost_ = 0;
  std::uint64_t stalled_at_ = UINT64_MAX; // the cursor that was unfinished, and since when
  std::int64_t stalled_since_ns_ = 0;
};

} // namespace fb
