// The MCAP reader (record/src/mcap_reader.cpp) on arbitrary bytes: fb-record info, recover and
// fb-replay read files from anywhere. It must end every scan with a verdict, touching no byte
// outside the input and allocating no more than a chunk's bounded claim.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fb/mcap.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size) {
  std::size_t sum = 0;
  fb::mcap::Visitor v;
  v.header = [&](const std::string &p, const std::string &l) { sum += p.size() + l.size(); };
  v.schema = [&](const fb::mcap::Schema &s) { sum += s.id + s.name.size() + s.data.size(); };
  v.channel = [&](const fb::mcap::Channel &c) { sum += c.id + c.topic.size() + c.metadata.size(); };
  v.message = [&](const fb::mcap::Message &m) { sum += m.channel_id + m.log_time + m.data.size(); };
  v.metadata = [&](const std::string &n, const fb::mcap::StringMap &kv) {
    sum += n.size() + kv.size();
  };
  v.chunk = [&](const std::string &c, std::uint64_t a, std::uint64_t b) {
    sum += c.size() + a + b;
  };
  auto end = fb::mcap::scan_bytes(std::string_view(reinterpret_cast<const char *>(data), size), v);
  if (end && end->valid > size)
    __builtin_trap(); // the readable part cannot be longer than the file
  return sum == 42 ? 0 : 0;
}
