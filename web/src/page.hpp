// The page's protocol on /ws (JSON text frames, images as binary frames):
//   server: {"type":"hello","blackboard":B,"allow":[...],"var_hz":HZ}
//           {"type":"components", ...components_json...}            when it changed
//           {"type":"vars","t":MS,"vars":[{"n","ty","m","s","r","w","l","at","gone"}]}
//              n name, ty type, m fb-record's message (value, seq, stamp_ns, writer) or null,
//              s a blob's summary, r writes/s, w writer, l link source, at when fb-web read it
//              (wall ms): only what changed since this client's last update
//           binary: u32 LE n, n bytes of JSON (the frame's meta: name, seq, frame, width,
//              height, format, camera, capture_ns), then the JPEG
//           {"type":"log","lines":[{"i","t","lv","n","x"}]}  the log's lines not sent yet (the
//              hub's last kLogKept at first): index, wall ms, level 1-5, writer, text
//           {"type":"reply","id":N,"ok":B,"code":C,"message":M}
//           {"type":"history","span_ms":S,"vars":{NAME:[[t_ms, value], ...]}}  on request: the
//              last minute of those variables, as fb-web read them (wall ms)
//   client: {"type":"frames","on":B}   {"type":"command","id":N, ...a steering command...}
//           {"type":"history","names":[NAME, ...]}  (at most 32 names answered)
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "hub.hpp"
#include "out.hpp"

namespace fb::web {

class PageSession {
public:
  PageSession(Hub &hub, std::vector<std::string> allow, std::string bb_name, double var_hz);
  ~PageSession();
  PageSession(const PageSession &) = delete;
  PageSession &operator=(const PageSession &) = delete;
  void open(Out &out);
  void flush(Out &out);
  void on_text(std::string_view s, Out &out);
  static std::string reply(std::uint32_t id, bool ok, int code, const std::string &message);

private:
  void frames(bool on);
  Hub &hub_;
  std::vector<std::string> allow_;
  std::string bb_name_;
  double var_hz_;
  std::uint64_t seen_version_ = 0, comps_version_ = 0, frame_version_ = 0, log_seen_ = 0;
  bool frames_ = false;
};

} // namespace fb::web
