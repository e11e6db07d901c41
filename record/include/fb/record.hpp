// Recording a blackboard to MCAP (fb-record) and reading a recording back (fb-record info).
//
// Each variable is a channel named as the variable, JSON-encoded with a JSON Schema per type
// (fb.Bool, fb.Int64, fb.Float64, fb.String, fb.Vector, fb.Blob): {"value", "seq", "stamp_ns",
// "writer"}; the log and publish times are the write's blackboard stamp. Images are
// foxglove.CompressedImage (JPEG) or foxglove.RawImage, so Foxglove Studio shows the camera.
// The component registry (states, holders, actuators, parameters, frequencies) is the channel
// fb/registry, one message each time it changes. The metadata record "fb-record" says where and
// how it was recorded and what was dropped.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "fb/mcap.hpp"
#include "fb/result.hpp"

namespace fb::record {

struct Options {
  std::string blackboard;
  std::string out;
  std::vector<std::string> include; // globs; none: everything but sys/
  std::vector<std::string> exclude;
  double duration_s = 0; // 0: until stopped
  bool jpeg = true;
  int jpeg_quality = 80;
  double image_hz = 0; // 0: every frame
  mcap::Compression compression = mcap::Compression::zstd;
  // > 0: record as a lockstep subscriber at this rate, after every component of each tick (the
  // clock waits for it), so every write of a lockstep run written at most once a tick is kept.
  double lockstep_hz = 0;
};

struct ChannelReport {
  std::string topic;
  std::uint64_t messages = 0;
  std::uint64_t dropped = 0; // writes that came and went before the recorder read them
};
struct Report {
  std::uint64_t messages = 0, dropped = 0, bytes = 0;
  double seconds = 0;
  std::vector<ChannelReport> channels;
  std::string ended; // why the recording ended: "stopped", "duration", kEndedGone
};
// Report::ended when fbd went away (fb-record then exits 4, as every client does, file complete).
inline constexpr const char *kEndedGone = "blackboard gone";

// The include/exclude rule: a name is recorded when it matches an include (or, with none, is not
// under sys/) and no exclude.
bool selected(const Options &o, const std::string &name);

// Records until stop is set, the duration passed or the blackboard went away; the file is then
// complete. started runs once the blackboard and the file are open. Error: the blackboard or the
// file could not be opened (nothing is left behind).
Result<Report> record(const Options &o, const std::atomic<bool> &stop,
                      const std::function<void()> &started = {});

// What is in a recording (fb-record info): read from the whole data section, so a recording that
// was never finished is described too.
struct ChannelInfo {
  std::uint16_t id = 0;
  std::string topic, schema, encoding;
  std::uint64_t messages = 0, dropped = 0;
  std::uint64_t bytes = 0; // message payloads
};
struct Info {
  std::string library, profile;
  std::uint64_t start_ns = 0, end_ns = 0, messages = 0, chunks = 0; // log times (epoch ns)
  std::uint64_t clock_offset_ns = 0; // log time - blackboard time (0: a file from before)
  std::uint64_t file_bytes = 0, compressed = 0, uncompressed = 0;
  std::vector<std::string> compressions;
  std::vector<ChannelInfo> channels;
  std::vector<std::string> components; // "Name (state)" from the last fb/registry message
  mcap::StringMap metadata;            // the "fb-record" metadata record
  bool complete = false;
  std::string stopped;              // when incomplete: where and why the readable part ends
  std::vector<std::string> damaged; // parts skipped as unreadable (the rest was read)
};
Result<Info> info(const std::string &path);
std::string format_info(const std::string &path, const Info &i);

// Writing a recording back into a blackboard (fb-replay). Every selected channel's messages are
// written to the variable of its name (declared with the recorded type if missing), images
// decoded to bgr8 (JPEG) or as recorded (raw), in the order of their log times:
//  - wall clock: at their recorded times from the first, scaled by 1/rate (0: 1);
//  - lockstep (fbd --clock external): the blackboard clock is driven by the recorded times, so
//    components step on recorded time (stepping the clock releases every component due and waits
//    for it). A recording made with fb-record --lockstep holds what was there at each tick: the
//    messages of tick t are written, then the clock steps to t, as the simulator did. In one made
//    at the writes, a message stamped t was written once the clock was at t: the clock steps to t
//    first. At the end the clock steps to the recording's last time. rate > 0 also paces this to
//    the wall clock; 0 runs as fast as the components step. A --lockstep recording of a lockstep
//    run replayed into the same components gives their recorded outputs (tests/record_test.cpp).
struct ReplayOptions {
  std::string file, blackboard;
  double rate = 0;
  bool lockstep = false;
  std::vector<std::string> include, exclude; // none: every channel but fb/registry
  double start_s = 0, end_s = 0;             // from the recording's first stamp; end 0: all
  bool loop = false;
};
struct ReplayReport {
  std::uint64_t written = 0, refused = 0;
  std::uint64_t loops = 0;
  double seconds = 0;
  std::map<std::string, std::string> refusals; // variable -> the first refusal's message
  std::string stopped;                         // a recording cut short: where it ended
};
Result<ReplayReport> replay(const ReplayOptions &o, const std::atomic<bool> &stop);

} // namespace fb::record
