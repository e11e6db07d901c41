// fb-web's view of one blackboard: each variable's latest value (as fb-record's JSON message, so
// the page and the Foxglove endpoint share it), the camera as JPEG, and the components with their
// contracts and statistics. WaitSet threads keep it current (no polling per client); the server
// thread takes what changed since its client last looked, at the client's pace. A slow or gone
// client therefore never holds up a blackboard reader: it only sees fewer, newer values.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "fb/blackboard.hpp"
#include "fb/follower.hpp"
#include "fb/log.hpp"
#include "fb/os.hpp"

namespace fb::web {

// CLOCK_REALTIME in ms (what a browser's Date.now() reads); CLOCK_MONOTONIC is fb::mono_ns().
double wall_ms();

struct Var {
  Handle h;
  std::string name;
  Type type = Type::none;
  std::string json;      // {"value":..,"seq":..,"stamp_ns":..,"writer":..}; "" if never written
  std::string summary;   // a blob: what it is ("image 640x480 bgr8", "blob 812 B")
  std::string pose;      // sim/robot, sim/ball: also as foxglove.PoseInFrame (as recordings have)
  std::string blob_json; // a blob of at most kBlobJsonMax bytes that is no image: as fb.Blob
  std::vector<double> where; // sim/robot, sim/ball: the value (the 3D scene is drawn from both)
  std::uint64_t seq = 0, stamp_ns = 0;
  std::string writer, link_src;
  double read_wall_ms = 0; // when fb-web read this value
  double rate_hz = 0;      // writes per second over the last second or more
  std::uint64_t version = 0;
  bool gone = false;
  // the rate's window
  std::int64_t win_start_ns = 0;
  std::uint64_t win_seq = 0;
  // The last kHistoryMs of a number or a short vector (at most kHistoryHz points a second, by
  // fb-web's read time): what a page that opens now plots and draws as the trail.
  std::deque<std::pair<double, Value>> history; // wall ms, the value
};
inline constexpr std::size_t kBlobJsonMax = 64 * 1024;
inline constexpr double kHistoryMs = 60000;
inline constexpr double kHistoryHz = 10;
inline constexpr std::size_t kHistoryMaxVector = 8;

// The camera's latest frame, encoded once for every client.
struct Frame {
  std::uint64_t version = 0;
  std::uint64_t capture_ns = 0; // the frame's capture stamp (blackboard clock)
  std::string meta;     // {"name","seq","frame","width","height","format","camera","capture_ns"}
  std::string foxglove; // foxglove.CompressedImage JSON of the same bytes, if wanted
  std::vector<unsigned char> jpeg;
};

// A line of the blackboard's log (fb/log.hpp), as the page and Foxglove send it.
struct LogEntry {
  std::uint64_t index = 0; // 1, 2, ... in the order this hub read them
  std::uint64_t wall_ns = 0;
  std::string page;     // {"i","t","lv","n","x"}: index, wall ms, level 1-5, name, text
  std::string foxglove; // foxglove.Log (fb-record's log_json)
};
// The log lines a hub keeps: a page that opens shows them, a Foxglove subscription gets them.
inline constexpr std::size_t kLogKept = 500;

struct HubConfig {
  double image_hz = 10; // at most this many frames a second are encoded
  int quality = 70;
  std::string camera = "Camera/image";
};

class Hub {
public:
  Hub(Blackboard bb, HubConfig c);
  ~Hub();
  Hub(const Hub &) = delete;
  Hub &operator=(const Hub &) = delete;

  // Starts the threads; changed() runs (on them) after each change: it must only post work.
  void start(std::function<void()> changed);
  void stop();
  // Ok until the blackboard goes.
  Status alive() const { return bb_.alive(); }
  // Epoch minus the blackboard's clock, taken at the start (as fb-record takes it): what turns a
  // stamp into the epoch time Foxglove shows, so live and recorded messages carry the same times.
  std::uint64_t epoch_offset_ns() const { return epoch_off_; }
  Blackboard &bb() { return bb_; }

  // Calls f for each variable whose version is above since (in name order), under the hub's lock;
  // returns the newest version.
  std::uint64_t changed_since(std::uint64_t since, const std::function<void(const Var &)> &f) const;
  // Calls f with the variable called name, if the hub has it, under the hub's lock.
  void with_var(const std::string &name, const std::function<void(const Var &)> &f) const;
  std::shared_ptr<const Frame> frame() const;
  // {"type":"history","span_ms":S,"vars":{NAME:[[t_ms, value], ...]}} of the named variables
  // (those with a history; at most 32 names).
  std::string history_json(const std::vector<std::string> &names) const;
  // Calls f for each kept log line past index after, oldest first, under the hub's lock; returns
  // the newest index.
  std::uint64_t log_since(std::uint64_t after,
                          const std::function<void(const LogEntry &)> &f) const;
  // {"components":[...]} with contracts, parameters' values and statistics; its version.
  std::pair<std::string, std::uint64_t> components() const;

  // Clients that want frames (the page's camera panel, a Foxglove subscription): without any, no
  // frame is encoded.
  std::atomic<int> want_frames{0}, want_foxglove_frames{0};

  // One pass of the main loop (new and removed variables, blobs, components); start() runs it
  // every 200 ms. For tests.
  void scan();

private:
  class Reader; // a Follower worker: each write into the table as it comes
  Follower::Lane add(const VarInfo &info, Handle h);
  void camera_loop();
  // false once the variable is gone (its worker lets it go)
  bool take(Handle h);
  void take_blob_summary(Var &v, const VarInfo &info);
  void encode_frame();
  void update_components();
  bool take_log(); // the log's new lines; whether there were any
  void notify();

  Blackboard bb_;
  HubConfig cfg_;
  std::uint64_t epoch_off_ = 0;
  std::function<void()> changed_;
  mutable std::mutex mu_; // vars_, version_'s increments, frame_, comps_
  std::map<std::string, Var> vars_;
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::string> by_handle_; // index, gen -> name
  bool added_ = false;                                                       // since the last scan
  std::atomic<std::uint64_t> version_{0};
  std::shared_ptr<const Frame> frame_;
  std::string comps_;
  std::uint64_t comps_version_ = 0;
  std::mutex scan_mu_; // one scan at a time (start()'s thread, or a test)
  Follower follower_;  // after vars_ and the maps: its workers use them
  std::thread main_, camera_;
  std::atomic<bool> stop_{false};
  Handle camera_h_{};
  std::atomic<bool> have_camera_{false};
  std::int64_t next_components_ns_ = 0;
  LogReader log_;                  // scan()'s
  std::deque<LogEntry> log_lines_; // under mu_
  std::uint64_t log_index_ = 0;
};

} // namespace fb::web
