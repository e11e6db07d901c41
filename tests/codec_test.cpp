// The tools' one JSON codec (fb/codec/json.hpp): every value type there and back, the refusals
// each with one line naming the input, and a dump that takes any bytes.
#include <cmath>
#include <gtest/gtest.h>

#include "fb/codec/json.hpp"

namespace {

using fb::Type;
using fb::Value;
using fb::codec::from_json;
using fb::codec::json;
using fb::codec::to_json;

TEST(Codec, EveryValueTypeGoesThereAndBack) {
  const std::pair<Value, Type> cases[] = {{Value{true}, Type::boolean},
                                          {Value{std::int64_t(-9000000000000)}, Type::int64},
                                          {Value{0.25}, Type::float64},
                                          {Value{std::string("Turn/rotation")}, Type::string},
                                          {Value{std::vector<double>{1.5, -2, 0}}, Type::vector}};
  for (auto &[v, t] : cases) {
    auto back = from_json(json::parse(fb::codec::dump(to_json(v))), t, "x");
    ASSERT_TRUE(back) << fb::type_name(t) << ": " << back.message();
    EXPECT_EQ(fb::to_string(*back), fb::to_string(v)) << fb::type_name(t);
    EXPECT_EQ(back->index(), v.index());
  }
}

TEST(Codec, WhatJsonCannotHoldIsWrittenAsNullAndReadBackAsNaN) {
  EXPECT_EQ(to_json(Value{NAN}), json(nullptr));
  EXPECT_EQ(to_json(Value{INFINITY}), json(nullptr));
  EXPECT_EQ(fb::codec::dump(to_json(Value{std::vector<double>{1, NAN}})), "[1.0,null]");
  EXPECT_EQ(to_json(Value{fb::BlobRef{640, 3}}), (json{{"blob_bytes", 640}}));
  EXPECT_EQ(to_json(Value{}), json(nullptr));
  auto d = from_json(json(nullptr), Type::float64, "x");
  ASSERT_TRUE(d);
  EXPECT_TRUE(std::isnan(std::get<double>(*d)));
  auto v = from_json(json::parse("[1,null]"), Type::vector, "x");
  ASSERT_TRUE(v);
  EXPECT_TRUE(std::isnan(std::get<std::vector<double>>(*v)[1]));
}

TEST(Codec, OtherWritersSpellingsAreTaken) {
  EXPECT_EQ(std::get<bool>(*from_json(json(1), Type::boolean, "x")), true);
  EXPECT_EQ(std::get<std::int64_t>(*from_json(json(3.0), Type::int64, "x")), 3);
  EXPECT_EQ(std::get<double>(*from_json(json("2.5"), Type::float64, "x")), 2.5);
  EXPECT_EQ(std::get<std::int64_t>(*from_json(json("7"), Type::int64, "x")), 7);
}

TEST(Codec, EachRefusalIsOneLineNamingTheInputAndWhatWasExpected) {
  const struct {
    json j;
    Type t;
    const char *message;
  } cases[] = {
      {json(0.5), Type::boolean, "Head/param/gain: expected true or false, got 0.5"},
      {json(1.5), Type::int64, "Head/param/gain: expected an integer, got 1.5"},
      {json(nullptr), Type::int64, "Head/param/gain: expected an integer, got null"},
      {json(1e300), Type::int64, "Head/param/gain: expected an integer, got 1e+300"},
      {json("abc"), Type::float64, "Head/param/gain: expected a number, got \"abc\""},
      {json(3), Type::string, "Head/param/gain: expected a string of at most 255 bytes, got 3"},
      {json(std::string(256, 'a')), Type::string,
       "Head/param/gain: expected a string of at most 255 bytes, got \"aaaaaaaa"},
      {json::parse("[1,\"a\"]"), Type::vector,
       "Head/param/gain: expected an array of numbers, got [1,\"a\"]"},
      {json(std::vector<double>(65, 0.0)), Type::vector,
       "Head/param/gain: expected an array of at most 64 numbers, got [0.0,"},
      {json(1), Type::blob, "Head/param/gain: expected a bool, int, double, string or vector"},
  };
  for (auto &c : cases) {
    auto r = from_json(c.j, c.t, "Head/param/gain");
    ASSERT_FALSE(r) << c.message;
    EXPECT_EQ(r.code(), fb::Errc::invalid_argument);
    EXPECT_EQ(r.message().rfind(c.message, 0), 0u) << r.message();
    EXPECT_EQ(r.message().find('\n'), std::string::npos);
    EXPECT_LE(r.message().size(), 160u) << "the value is abridged";
  }
}

TEST(Codec, ADumpOfBytesThatAreNotUtf8NeverThrows) {
  json j = {{"value", std::string("ok\xff\xfe")}};
  std::string out;
  EXPECT_NO_THROW(out = fb::codec::dump(j));
  EXPECT_EQ(out, "{\"value\":\"ok\xEF\xBF\xBD\xEF\xBF\xBD\"}");
  EXPECT_THROW((void)j.dump(), json::type_error)
      << "what a plain dump does (so the wrapper counts)";
}

TEST(Codec, AComponentHasOneFieldSetAndAHungOneShowsAsHung) {
  fb::ComponentInfo c;
  c.name = "Head", c.state = fb::ComponentState::active, c.pid = 42, c.alive = true;
  c.hung = true, c.freq_hz = 30, c.actuators = {"head"}, c.activations = 2;
  c.holders = {{"FollowBall", true}, {"fbctl", false}};
  c.params = {{"gain", Type::float64, 0.5, 0, 2, "rad/s per rad"}};
  json j = to_json(c);
  EXPECT_EQ(j["state"], "active") << "the registry's state";
  EXPECT_EQ(j["shown_state"], "hung") << "what a person must see";
  EXPECT_EQ(j["holders"][1], (json{{"name", "fbctl"}, {"component", false}}));
  EXPECT_EQ(j["params"][0]["doc"], "rad/s per rad");
  EXPECT_EQ(j["params"][0]["type"], "double");
  for (const char *k : {"name", "state", "shown_state", "pid", "alive", "hung", "freq_hz",
                        "actuators", "holders", "activations", "params"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j.size(), 11u);
}

} // namespace
