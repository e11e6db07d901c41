// LoLA's packet layer (fb/nao/lola.hpp): what we encode, a second MessagePack implementation
// (Python's, tests/helpers/lola_check.py, with LoLA's layout from the teams' open code) reads as
// LoLA's, and what it encodes we decode; a packet that is not LoLA's is refused in one line.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>

#include "fb/nao/lola.hpp"

using namespace fb::nao::lola;

namespace {

// Element i of the key at place `base` of its table: base + i / 100 (what lola_check.py expects).
template <std::size_t N> void pattern(std::array<float, N> &a, int base) {
  for (std::size_t i = 0; i < N; ++i)
    a[i] = float(base + double(i) / 100);
}

Sensors patterned() {
  Sensors s;
  pattern(s.position, 0), pattern(s.stiffness, 1), pattern(s.current, 2);
  pattern(s.temperature, 3);
  for (std::size_t i = 0; i < s.status.size(); ++i)
    s.status[i] = std::int32_t(400 + i);
  pattern(s.accelerometer, 5), pattern(s.gyroscope, 6), pattern(s.angles, 7), pattern(s.fsr, 8);
  pattern(s.touch, 9), pattern(s.sonar, 10), pattern(s.battery, 11);
  for (std::size_t i = 0; i < 4; ++i)
    s.robot_config[i] = "id" + std::to_string(i);
  return s;
}

std::string slurp(const std::string &p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

std::vector<char> bytes(std::initializer_list<int> b) {
  std::vector<char> v;
  for (int x : b)
    v.push_back(char(x));
  return v;
}

} // namespace

TEST(Lola, ARoundTripKeepsEveryValue) {
  Sensors s = patterned();
  auto p = encode(s);
  EXPECT_LT(p.size(), 1200u) << "a LoLA sensor packet is ~900 bytes";
  auto d = decode_sensors(p.data(), p.size());
  ASSERT_TRUE(d) << d.message();
  EXPECT_EQ(d->position, s.position);
  EXPECT_EQ(d->status, s.status);
  EXPECT_EQ(d->fsr, s.fsr);
  EXPECT_EQ(d->robot_config, s.robot_config);
  Commands c;
  pattern(c.position, 0), pattern(c.stiffness, 1), pattern(c.left_eye, 5);
  c.sonar = {false, true};
  auto q = encode(c);
  auto e = decode_commands(q.data(), q.size());
  ASSERT_TRUE(e) << e.message();
  EXPECT_EQ(e->position, c.position);
  EXPECT_EQ(e->left_eye, c.left_eye);
  EXPECT_EQ(e->sonar, c.sonar);
}

// Python's msgpack reads our sensor packet as LoLA's (keys, lengths, order, float32) and writes
// a command packet we decode to the values it meant.
TEST(Lola, ASecondMessagePackImplementationAgrees) {
  const std::string in = testing::TempDir() + "lola_sensors.bin",
                    out = testing::TempDir() + "lola_commands.bin",
                    log = testing::TempDir() + "lola_check.log";
  auto p = encode(patterned());
  std::ofstream(in, std::ios::binary).write(p.data(), std::streamsize(p.size()));
  std::string cmd = std::string("/usr/bin/python3 ") + FB_SOURCE_DIR +
                    "/tests/helpers/lola_check.py " + in + " " + out + " > " + log + " 2>&1";
  int rc = std::system(cmd.c_str());
  ASSERT_EQ(rc, 0) << slurp(log);
  std::string q = slurp(out);
  auto c = decode_commands(q.data(), q.size());
  ASSERT_TRUE(c) << c.message();
  Commands want;
  pattern(want.position, 0), pattern(want.stiffness, 1), pattern(want.chest, 2);
  pattern(want.left_ear, 3), pattern(want.right_ear, 4), pattern(want.left_eye, 5);
  pattern(want.right_eye, 6), pattern(want.left_foot, 7), pattern(want.right_foot, 8);
  pattern(want.skull, 9);
  EXPECT_EQ(c->position, want.position) << "LoLA's joint order both ways";
  EXPECT_EQ(c->right_eye, want.right_eye);
  EXPECT_EQ(c->skull, want.skull);
  EXPECT_EQ(c->sonar, (std::array<bool, 2>{true, false}));
}

// What is not LoLA's is refused, naming what was wrong; nothing crashes or allocates its claim.
TEST(Lola, APacketThatIsNotLolasIsRefusedInOneLine) {
  auto good = encode(patterned());
  auto refused = [](const std::vector<char> &p, const char *why) {
    auto d = decode_sensors(p.data(), p.size());
    EXPECT_FALSE(d) << why;
    if (!d) {
      EXPECT_NE(d.message().find(why), std::string::npos) << d.message();
      EXPECT_EQ(d.message().find('\n'), std::string::npos);
    }
  };
  refused({good.begin(), good.begin() + long(good.size() / 2)}, "not MessagePack");
  refused(std::vector<char>(kMaxPacket + 1, 0), "more than 8192");
  auto trailing = good;
  trailing.push_back(char(0xc0));
  refused(trailing, "1 bytes after the map");
  refused(bytes({0x91, 0x01}), "expected a map");
  // A map claiming 2^32 - 1 entries, an array claiming 2^32 - 1 elements: five bytes each.
  refused(bytes({0xdf, 0xff, 0xff, 0xff, 0xff}), "not MessagePack");
  refused(bytes({0x81, 0xa8, 'P', 'o', 's', 'i', 't', 'i', 'o', 'n', 0xdd, 0xff, 0xff, 0xff, 0xff}),
          "not MessagePack");
  // The rest: one key changed at a time, with Python-free hand-made packets via our encoder.
  Sensors s = patterned();
  s.position[3] = NAN;
  refused(encode(s), "Position[3]: expected a finite number");
  refused(bytes({0x81, 0xa8, 'P', 'o', 's', 'i', 't', 'i', 'o', 'n', 0x91, 0x00}),
          "Position: expected an array of 25");
  // Sonar: [1e300 as float64, 0.0]: beyond float32, it would have become an infinity.
  refused(bytes({0x81, 0xa5, 'S',  'o',  'n',  'a',  'r',  0x92, 0xcb, 0x7e, 0x37,
                 0xe4, 0x3c, 0x88, 0x00, 0x75, 0x9c, 0xca, 0,    0,    0,    0}),
          "Sonar[0]: expected a finite number");
  auto empty_map = bytes({0x80});
  refused(empty_map, "no Position");
  Commands c;
  auto q = encode(c);
  auto d = decode_sensors(q.data(), q.size());
  EXPECT_FALSE(d) << "a command packet is not a sensor packet";
}
