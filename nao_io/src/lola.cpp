#include "fb/nao/lola.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <msgpack.hpp>
#include <span>

namespace fb::nao::lola {

namespace {

// Arrays of one packet, in table order: where each key's values go.
struct Field {
  const Key *key;
  float *floats = nullptr;        // numbers
  std::int32_t *ints = nullptr;   // Status
  std::string *strings = nullptr; // RobotConfig
  bool *bools = nullptr;          // a command's Sonar
};

std::vector<Field> fields(Sensors &s) {
  const Key *k = kSensorKeys;
  return {{&k[0], s.position.data()},
          {&k[1], s.stiffness.data()},
          {&k[2], s.current.data()},
          {&k[3], s.temperature.data()},
          {&k[4], nullptr, s.status.data()},
          {&k[5], s.accelerometer.data()},
          {&k[6], s.gyroscope.data()},
          {&k[7], s.angles.data()},
          {&k[8], s.fsr.data()},
          {&k[9], s.touch.data()},
          {&k[10], s.sonar.data()},
          {&k[11], s.battery.data()},
          {&k[12], nullptr, nullptr, s.robot_config.data()}};
}

std::vector<Field> fields(Commands &c) {
  const Key *k = kCommandKeys;
  return {{&k[0], c.position.data()},
          {&k[1], c.stiffness.data()},
          {&k[2], c.chest.data()},
          {&k[3], c.left_ear.data()},
          {&k[4], c.right_ear.data()},
          {&k[5], c.left_eye.data()},
          {&k[6], c.right_eye.data()},
          {&k[7], c.left_foot.data()},
          {&k[8], c.right_foot.data()},
          {&k[9], c.skull.data()},
          {&k[10], nullptr, nullptr, nullptr, c.sonar.data()}};
}

// A float32 as the robot sends it, always 0xca + 4 bytes: msgpack-c packs an integral float
// (0.0, 1.0) as an integer, which a reader that takes LoLA's f32 (the HULKs') would refuse.
void put_f32(msgpack::sbuffer &buf, float v) {
  std::uint32_t u;
  std::memcpy(&u, &v, 4);
  const char b[5] = {char(0xca), char(u >> 24), char(u >> 16), char(u >> 8), char(u)};
  buf.write(b, 5);
}

std::vector<char> pack(const std::vector<Field> &fs) {
  msgpack::sbuffer buf;
  msgpack::packer<msgpack::sbuffer> pk(buf);
  pk.pack_map(std::uint32_t(fs.size()));
  for (const Field &f : fs) {
    pk.pack(std::string(f.key->name));
    pk.pack_array(std::uint32_t(f.key->length));
    for (std::size_t i = 0; i < f.key->length; ++i) {
      if (f.floats)
        put_f32(buf, f.floats[i]);
      else if (f.ints)
        pk.pack_int32(f.ints[i]);
      else if (f.strings)
        pk.pack(f.strings[i]);
      else
        pk.pack(f.bools[i]);
    }
  }
  return {buf.data(), buf.data() + buf.size()};
}

Status bad(const std::string &what) {
  return {Errc::invalid_argument, "LoLA packet: " + what};
}

// One element into its field; false if it is not of the field's kind (or not finite).
bool take(const Field &f, std::size_t i, const msgpack::object &o) {
  using T = msgpack::type::object_type;
  if (f.strings) {
    if (o.type != T::STR)
      return false;
    f.strings[i].assign(o.via.str.ptr, o.via.str.size);
    return true;
  }
  if (f.bools) {
    if (o.type != T::BOOLEAN)
      return false;
    f.bools[i] = o.via.boolean;
    return true;
  }
  double v;
  if (o.type == T::FLOAT32 || o.type == T::FLOAT64)
    v = o.via.f64;
  else if (o.type == T::POSITIVE_INTEGER)
    v = double(o.via.u64);
  else if (o.type == T::NEGATIVE_INTEGER)
    v = double(o.via.i64);
  else
    return false;
  if (!std::isfinite(v))
    return false;
  if (f.ints) {
    if (v != std::floor(v) || std::abs(v) > 2147483647.0)
      return false;
    f.ints[i] = std::int32_t(v);
  } else {
    if (std::abs(v) > double(std::numeric_limits<float>::max()))
      return false; // a float64 past float32's range would become an infinity (found by fuzzing)
    f.floats[i] = float(v);
  }
  return true;
}

// Bounded before anything is allocated: a hostile length cannot make msgpack-c reserve it.
msgpack::unpack_limit limits() {
  return msgpack::unpack_limit(64, 64, 256, 0, 0, 3);
}

Status unpack(const char *data, std::size_t size, const std::vector<Field> &fs) {
  if (size > kMaxPacket)
    return bad(std::to_string(size) + " bytes, more than " + std::to_string(kMaxPacket));
  msgpack::object_handle oh;
  try {
    std::size_t off = 0;
    oh = msgpack::unpack(data, size, off, nullptr, nullptr, limits());
    if (off != size)
      return bad(std::to_string(size - off) + " bytes after the map");
  } catch (const std::exception &e) {
    return bad(std::string("not MessagePack within LoLA's limits (") + e.what() + ")");
  }
  const msgpack::object &root = oh.get();
  if (root.type != msgpack::type::MAP)
    return bad("expected a map");
  std::vector<bool> seen(fs.size());
  for (const auto &kv : std::span(root.via.map.ptr, root.via.map.size)) {
    if (kv.key.type != msgpack::type::STR)
      return bad("a key that is not a string");
    std::string_view key(kv.key.via.str.ptr, kv.key.via.str.size);
    for (std::size_t k = 0; k < fs.size(); ++k) {
      if (key != fs[k].key->name)
        continue;
      const Field &f = fs[k];
      if (kv.val.type != msgpack::type::ARRAY || kv.val.via.array.size != f.key->length)
        return bad(std::string(f.key->name) + ": expected an array of " +
                   std::to_string(f.key->length));
      for (std::size_t i = 0; i < f.key->length; ++i)
        if (!take(f, i, kv.val.via.array.ptr[i]))
          return bad(std::string(f.key->name) + "[" + std::to_string(i) + "]: expected " +
                     (f.strings ? "a string"
                      : f.bools ? "a boolean"
                                : "a finite number"));
      seen[k] = true;
    }
  }
  for (std::size_t k = 0; k < fs.size(); ++k)
    if (!seen[k])
      return bad(std::string("no ") + fs[k].key->name);
  return {};
}

} // namespace

std::vector<char> encode(const Sensors &s) {
  return pack(fields(const_cast<Sensors &>(s)));
}

std::vector<char> encode(const Commands &c) {
  return pack(fields(const_cast<Commands &>(c)));
}

Result<Sensors> decode_sensors(const char *data, std::size_t size) {
  Sensors s;
  if (auto st = unpack(data, size, fields(s)); !st)
    return Error{st.code(), st.message()};
  return s;
}

Result<Commands> decode_commands(const char *data, std::size_t size) {
  Commands c;
  if (auto st = unpack(data, size, fields(c)); !st)
    return Error{st.code(), st.message()};
  return c;
}

bool Framer::feed(const char *data, std::size_t size, std::int64_t now_ns) {
  const bool truncated = pending() > 0 && now_ns - last_feed_ > kPartialNs;
  last_feed_ = now_ns;
  // What was given out is gone, and so is a truncated packet: keep only what is pending.
  buf_.erase(buf_.begin(), truncated ? buf_.end() : buf_.begin() + std::ptrdiff_t(at_));
  at_ = 0;
  buf_.insert(buf_.end(), data, data + size);
  return truncated;
}

namespace {

bool is_map(char c) {
  auto b = static_cast<unsigned char>(c);
  return (b >= 0x80 && b <= 0x8f) || b == 0xde || b == 0xdf;
}

} // namespace

// Every LoLA packet is a map: after bytes that are not one, the next byte that can begin a map
// (fixmap 0x80-0x8f, map16 0xde, map32 0xdf) is where a packet may start again. What is skipped
// is one refusal, and a good packet that came in the same read behind it is still read.
void Framer::resync() {
  auto from = buf_.begin() + std::ptrdiff_t(at_) + 1;
  at_ = std::size_t(std::find_if(from, buf_.end(), is_map) - buf_.begin());
}

Framer::Next Framer::next(std::string_view &packet, std::string &why) {
  const char *p = buf_.data() + at_;
  const std::size_t n = pending();
  if (n == 0)
    return Next::more;
  if (!is_map(*p)) {
    char hex[8];
    std::snprintf(hex, sizeof hex, "0x%02x", unsigned(static_cast<unsigned char>(*p)));
    why = std::string("expected a map, not a packet starting with byte ") + hex;
    resync();
    return Next::bad;
  }
  std::size_t off = 0;
  try {
    // Parsed to find its end; decode_* parses it again (a packet is ~1 KB: cheaper than copying
    // msgpack-c's zone out).
    msgpack::object_handle whole =
        msgpack::unpack(p, std::min(n, kMaxPacket), off, nullptr, nullptr, limits());
  } catch (const msgpack::insufficient_bytes &) {
    if (n < kMaxPacket)
      return Next::more;
    why = std::to_string(n) + " bytes without a whole packet (at most " +
          std::to_string(kMaxPacket) + ")";
    resync();
    return Next::bad;
  } catch (const std::exception &e) {
    why = std::string("not MessagePack within LoLA's limits (") + e.what() + ")";
    resync();
    return Next::bad;
  }
  packet = std::string_view(p, off);
  at_ += off;
  return Next::packet;
}

} // namespace fb::nao::lola
