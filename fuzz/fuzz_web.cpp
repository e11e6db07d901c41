// libFuzzer: what a browser or a Foxglove client may send fb-web (web/src/page.cpp, foxglove.cpp,
// steer.cpp), on a real in-process blackboard with a few variables, through the sessions the
// server runs. The first byte picks the path: the page's text, a Foxglove text or binary frame,
// or a steering command. Nothing may throw or crash, and every text frame fb-web answers with is
// valid JSON.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "board.hpp"
#include "components.hpp"
#include "foxglove.hpp"
#include "hub.hpp"
#include "page.hpp"

namespace {

const std::vector<std::string> kAllow{"A/*", "modulate:*", "connect:*", "disconnect:*"};

fb::web::Hub &hub() {
  static fb::web::Hub h = [] {
    fb::detail::SegmentConfig cfg;
    cfg.capacity = 64;
    cfg.pools = {{4096, 4}};
    fb::Blackboard bb = fuzz::make_board("fuzz_web", cfg);
    (void)bb.set("A/x", 1.0);
    (void)bb.set("A/n", std::int64_t{2});
    (void)bb.set("A/s", std::string("s"));
    (void)bb.set("A/v", std::vector<double>{1, 2, 3});
    (void)bb.connect("A/x", "A/y");
    return fb::web::Hub(std::move(bb), {});
  }();
  return h;
}

struct Check : fb::web::Out {
  void text(std::string s) override {
    if (nlohmann::json::parse(s, nullptr, false).is_discarded())
      std::abort(); // fb-web sent a text frame that is not JSON
  }
  void binary(std::string) override {}
  void steer(std::uint32_t id, std::string command) override {
    auto r = fb::web::steer(hub().bb(), kAllow, "fuzz", command);
    text(fb::web::PageSession::reply(id, r.ok, r.code, r.message));
  }
};

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size) {
  static bool scanned = (hub().scan(), true);
  (void)scanned;
  if (size == 0)
    return 0;
  std::string_view in(reinterpret_cast<const char *>(data) + 1, size - 1);
  Check out;
  static fb::web::fox::Channels channels;
  switch (data[0] % 4) {
  case 0: {
    fb::web::PageSession page(hub(), kAllow, "fuzz", 30);
    page.open(out);
    page.on_text(in, out);
    page.flush(out);
    break;
  }
  case 1:
  case 2: {
    fb::web::fox::Session s(hub(), channels, kAllow, "fuzz", "Camera/image");
    s.open(out);
    s.flush(out);
    if (data[0] % 4 == 1)
      s.on_text(in, out);
    else
      s.on_binary(in, out);
    s.flush(out);
    break;
  }
  default:
    out.steer(1, std::string(in));
  }
  return 0;
}
