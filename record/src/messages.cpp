// The recorded messages' JSON. Foxglove's image schemas are its published JSON Schemas (fields
// timestamp, frame_id, format|encoding, data as base64); our own fields ride beside them.
#include "fb/record/messages.hpp"
#include <charconv>

#include <array>
#include <cmath>
#include <fnmatch.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "fb/codec/json.hpp"
#include "fb/nao/frame.hpp"

namespace fb::record::msg {

using codec::dump;
using nlohmann::json;

namespace {

json meta_props() {
  return {{"seq", {{"type", "integer"}}},
          {"stamp_ns", {{"type", "integer"}}},
          {"writer", {{"type", "string"}}}};
}

std::string value_schema(const char *title, json value) {
  json props = meta_props();
  props["value"] = std::move(value);
  return json{{"title", title}, {"type", "object"}, {"properties", props}}.dump();
}

json time_schema() {
  return {{"type", "object"},
          {"properties",
           {{"sec", {{"type", "integer"}, {"minimum", 0}}},
            {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}}}};
}

std::string image_schema(bool compressed) {
  json props = meta_props();
  props["timestamp"] = time_schema();
  props["frame_id"] = {{"type", "string"}};
  props["data"] = {{"type", "string"}, {"contentEncoding", "base64"}};
  props["frame"] = {{"type", "integer"}};
  if (compressed) {
    props["format"] = {{"type", "string"}};
  } else {
    for (const char *k : {"width", "height", "step"})
      props[k] = {{"type", "integer"}, {"minimum", 0}};
    props["encoding"] = {{"type", "string"}};
  }
  return json{{"title", compressed ? "foxglove.CompressedImage" : "foxglove.RawImage"},
              {"type", "object"},
              {"properties", props}}
      .dump();
}

std::string pose_schema() {
  auto xyz = [](std::initializer_list<const char *> keys) {
    json p = json::object();
    for (const char *k : keys)
      p[k] = {{"type", "number"}};
    return json{{"type", "object"}, {"properties", p}};
  };
  json pose{{"type", "object"},
            {"properties",
             {{"position", xyz({"x", "y", "z"})}, {"orientation", xyz({"x", "y", "z", "w"})}}}};
  return json{{"title", "foxglove.PoseInFrame"},
              {"type", "object"},
              {"properties",
               {{"timestamp", time_schema()}, {"frame_id", {{"type", "string"}}}, {"pose", pose}}}}
      .dump();
}

const char *raw_encoding(PixelFormat f) {
  switch (f) {
  case PixelFormat::gray8:
    return "mono8";
  case PixelFormat::rgb8:
    return "rgb8";
  case PixelFormat::yuv422:
    return "yuyv";
  default:
    return "bgr8";
  }
}

} // namespace

bool any_glob(const std::vector<std::string> &globs, const std::string &name) {
  for (auto &g : globs)
    if (fnmatch(g.c_str(), name.c_str(), 0) == 0)
      return true;
  return false;
}

static std::string log_schema() {
  return json{{"title", "foxglove.Log"},
              {"type", "object"},
              {"properties",
               {{"timestamp", time_schema()},
                {"level", {{"type", "integer"}, {"minimum", 0}, {"maximum", 5}}},
                {"message", {{"type", "string"}}},
                {"name", {{"type", "string"}}},
                {"file", {{"type", "string"}}},
                {"line", {{"type", "integer"}, {"minimum", 0}}},
                {"pid", {{"type", "integer"}}},
                {"seq", {{"type", "integer"}}}}}}
      .dump();
}

static std::string object_schema(const char *title, std::initializer_list<const char *> keys) {
  json props = json::object();
  for (const char *k : keys)
    props[k] = json::object();
  return json{{"title", title}, {"type", "object"}, {"properties", props}}.dump();
}

std::vector<mcap::Schema> schemas() {
  const char *js = "jsonschema";
  return {
      {kBool, "fb.Bool", js, value_schema("fb.Bool", {{"type", "boolean"}})},
      {kInt64, "fb.Int64", js, value_schema("fb.Int64", {{"type", "integer"}})},
      {kFloat64, "fb.Float64", js, value_schema("fb.Float64", {{"type", {"number", "null"}}})},
      {kString, "fb.String", js, value_schema("fb.String", {{"type", "string"}})},
      {kVector, "fb.Vector", js,
       value_schema("fb.Vector", {{"type", "array"}, {"items", {{"type", {"number", "null"}}}}})},
      {kBlob, "fb.Blob", js,
       value_schema("fb.Blob", {{"type", "string"}, {"contentEncoding", "base64"}})},
      {kCompressedImage, "foxglove.CompressedImage", js, image_schema(true)},
      {kRawImage, "foxglove.RawImage", js, image_schema(false)},
      {kPoseInFrame, "foxglove.PoseInFrame", js, pose_schema()},
      {kLog, "foxglove.Log", js, log_schema()},
      {kSceneUpdate, "foxglove.SceneUpdate", js,
       object_schema("foxglove.SceneUpdate", {"deletions", "entities"})},
      {kFrameTransform, "foxglove.FrameTransform", js,
       object_schema("foxglove.FrameTransform", {"timestamp", "parent_frame_id", "child_frame_id",
                                                 "translation", "rotation"})},
      {kRegistry, "fb.Registry", js,
       json{{"title", "fb.Registry"},
            {"type", "object"},
            {"properties", {{"components", {{"type", "array"}}}}}}
           .dump()},
  };
}

std::uint16_t schema_for(Type t, bool image, bool jpeg) {
  switch (t) {
  case Type::boolean:
    return kBool;
  case Type::int64:
    return kInt64;
  case Type::float64:
    return kFloat64;
  case Type::string:
    return kString;
  case Type::vector:
    return kVector;
  case Type::blob:
    return image ? (jpeg ? kCompressedImage : kRawImage) : kBlob;
  default:
    return 0;
  }
}

std::string sample_json(const Sample &s) {
  return dump({{"value", codec::to_json(s.value)},
               {"seq", s.seq},
               {"stamp_ns", s.stamp_ns},
               {"writer", s.writer}});
}

std::uint64_t clock_offset(const mcap::StringMap &md) {
  auto it = md.find(kClockOffset);
  if (it == md.end())
    return 0;
  std::uint64_t v = 0;
  auto [end, ec] = std::from_chars(it->second.data(), it->second.data() + it->second.size(), v);
  return ec == std::errc() && end == it->second.data() + it->second.size() ? v : 0;
}

std::string base64(const unsigned char *p, std::size_t n) {
  static const char *t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string o;
  o.reserve((n + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < n; i += 3) {
    std::uint32_t v = (p[i] << 16) | (p[i + 1] << 8) | p[i + 2];
    o += t[v >> 18], o += t[(v >> 12) & 63], o += t[(v >> 6) & 63], o += t[v & 63];
  }
  if (i < n) {
    std::uint32_t v = p[i] << 16 | (i + 1 < n ? p[i + 1] << 8 : 0);
    o += t[v >> 18], o += t[(v >> 12) & 63];
    o += i + 1 < n ? t[(v >> 6) & 63] : '=';
    o += '=';
  }
  return o;
}

bool unbase64(std::string_view s, std::string &out) {
  static const auto rev = [] {
    std::array<int, 256> r{};
    r.fill(-1);
    const char *t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for (int i = 0; i < 64; ++i)
      r[static_cast<unsigned char>(t[i])] = i;
    return r;
  }();
  out.clear();
  if (s.size() % 4)
    return false;
  out.reserve(s.size() / 4 * 3);
  for (std::size_t i = 0; i < s.size(); i += 4) {
    int pad = (s[i + 3] == '=') + (s[i + 2] == '=' && s[i + 3] == '=');
    if (pad && i + 4 != s.size())
      return false;
    std::uint32_t v = 0;
    for (int k = 0; k < 4; ++k) {
      int d = k >= 4 - pad ? 0 : rev[static_cast<unsigned char>(s[i + k])];
      if (d < 0)
        return false;
      v = v << 6 | std::uint32_t(d);
    }
    out += char(v >> 16);
    if (pad < 2)
      out += char((v >> 8) & 0xFF);
    if (pad < 1)
      out += char(v & 0xFF);
  }
  return true;
}

std::string blob_json(const BlobView &v, const std::string &writer, bool jpeg, int quality) {
  const BlobHeader &h = v.header();
  auto bytes = v.data();
  const auto *u = reinterpret_cast<const unsigned char *>(bytes.data());
  json j{{"seq", v.seq()}, {"stamp_ns", v.stamp_ns()}, {"writer", writer}};
  if (h.format == PixelFormat::none) {
    j["value"] = base64(u, bytes.size());
    return dump(j);
  }
  if (!validate_image(h, bytes.size()))
    return {};
  j["timestamp"] = {{"sec", h.capture_ns / 1000000000}, {"nsec", h.capture_ns % 1000000000}};
  j["frame_id"] = "camera";
  j["frame"] = h.frame;
  if (jpeg) {
    std::vector<unsigned char> out;
    if (!encode_jpeg(v, quality, out))
      return {};
    return jpeg_json(v, writer, out);
  }
  if (h.format == PixelFormat::hsv8) { // Foxglove has no HSV: stored as BGR
    cv::Mat scratch, m = nao::to_bgr(h, bytes.data(), scratch);
    j["encoding"] = "bgr8", j["width"] = h.width, j["height"] = h.height, j["step"] = m.step[0];
    j["data"] = base64(m.data, m.step[0] * m.rows);
    return dump(j);
  }
  j["encoding"] = raw_encoding(h.format);
  j["width"] = h.width, j["height"] = h.height, j["step"] = h.stride;
  j["data"] = base64(u, std::size_t(h.stride) * h.height);
  return dump(j);
}

bool encode_jpeg(const BlobView &v, int quality, std::vector<unsigned char> &out) {
  const BlobHeader &h = v.header();
  if (h.format == PixelFormat::none || !validate_image(h, v.data().size()))
    return false;
  cv::Mat scratch, m = nao::to_bgr(h, v.data().data(), scratch);
  return !m.empty() && cv::imencode(".jpg", m, out, {cv::IMWRITE_JPEG_QUALITY, quality});
}

std::string jpeg_json(const BlobView &v, const std::string &writer,
                      const std::vector<unsigned char> &jpeg) {
  const BlobHeader &h = v.header();
  json j{{"seq", v.seq()}, {"stamp_ns", v.stamp_ns()}, {"writer", writer}};
  j["timestamp"] = {{"sec", h.capture_ns / 1000000000}, {"nsec", h.capture_ns % 1000000000}};
  j["frame_id"] = "camera";
  j["frame"] = h.frame;
  j["format"] = "jpeg";
  j["data"] = base64(jpeg.data(), jpeg.size());
  return dump(j);
}

namespace {

json stamp(std::uint64_t t) {
  return {{"sec", t / 1000000000}, {"nsec", t % 1000000000}};
}
json xyz(double x, double y, double z) {
  return {{"x", x}, {"y", y}, {"z", z}};
}
json yaw_quat(double yaw) {
  return {{"x", 0.0}, {"y", 0.0}, {"z", std::sin(yaw / 2)}, {"w", std::cos(yaw / 2)}};
}
json rgba(double r, double g, double b, double a = 1) {
  return {{"r", r}, {"g", g}, {"b", b}, {"a", a}};
}
// One entity of a SceneUpdate, every primitive list present (Foxglove's schema has them all).
json entity(const char *id, std::uint64_t t, json cubes, json spheres, json lines) {
  json e{{"timestamp", stamp(t)}, {"frame_id", "field"},   {"id", id},
         {"lifetime", stamp(0)},  {"frame_locked", false}, {"metadata", json::array()},
         {"cubes", cubes},        {"spheres", spheres},    {"lines", lines}};
  for (const char *k : {"arrows", "cylinders", "triangles", "texts", "models"})
    e[k] = json::array();
  return e;
}

} // namespace

std::string scene_json(const std::vector<double> *robot, const std::vector<double> *ball,
                       std::uint64_t t) {
  const json flat = {{"position", xyz(0, 0, -0.005)}, {"orientation", yaw_quat(0)}};
  json field_lines = json::array();
  auto line = [&](const std::vector<std::pair<double, double>> &pts, bool loop) {
    json ps = json::array();
    for (auto [x, y] : pts)
      ps.push_back(xyz(x, y, 0.001));
    field_lines.push_back({{"type", loop ? 1 : 0},
                           {"pose", {{"position", xyz(0, 0, 0)}, {"orientation", yaw_quat(0)}}},
                           {"thickness", 0.05},
                           {"scale_invariant", false},
                           {"points", ps},
                           {"color", rgba(1, 1, 1)},
                           {"colors", json::array()},
                           {"indices", json::array()}});
  };
  line({{-4.5, -3}, {4.5, -3}, {4.5, 3}, {-4.5, 3}}, true); // the field's 9 x 6 m
  line({{0, -3}, {0, 3}}, false);                           // the halfway line
  json entities = json::array();
  entities.push_back(entity(
      "field", t,
      json::array(
          {{{"pose", flat}, {"size", xyz(10.4, 7.4, 0.01)}, {"color", rgba(0.1, 0.5, 0.2)}}}),
      json::array(), field_lines));
  if (robot && robot->size() >= 3)
    entities.push_back(entity("robot", t,
                              json::array({{{"pose",
                                             {{"position", xyz((*robot)[0], (*robot)[1], 0.287)},
                                              {"orientation", yaw_quat((*robot)[2])}}},
                                            {"size", xyz(0.31, 0.275, 0.574)}, // a Nao V6
                                            {"color", rgba(0.3, 0.45, 0.9)}}}),
                              json::array(), json::array()));
  if (ball && ball->size() >= 2)
    entities.push_back(entity("ball", t, json::array(),
                              json::array({{{"pose",
                                             {{"position", xyz((*ball)[0], (*ball)[1], 0.0325)},
                                              {"orientation", yaw_quat(0)}}},
                                            {"size", xyz(0.065, 0.065, 0.065)},
                                            {"color", rgba(1, 0.45, 0)}}}),
                              json::array()));
  return dump({{"deletions", json::array()}, {"entities", entities}});
}

std::string transform_json(const std::vector<double> &robot, std::uint64_t t) {
  if (robot.size() < 3)
    return {};
  return dump({{"timestamp", stamp(t)},
               {"parent_frame_id", "field"},
               {"child_frame_id", "robot"},
               {"translation", xyz(robot[0], robot[1], 0)},
               {"rotation", yaw_quat(robot[2])}});
}

std::string pose_json(const Sample &s, bool yaw, std::uint64_t epoch_off) {
  auto *v = std::get_if<std::vector<double>>(&s.value);
  if (!v || v->size() < 3)
    return {};
  const auto &p = *v;
  double z = yaw ? 0 : p[2], half = yaw ? p[2] / 2 : 0; // the robot: a heading about z
  const std::uint64_t t = s.stamp_ns + epoch_off;
  return dump({{"timestamp", {{"sec", t / 1000000000}, {"nsec", t % 1000000000}}},
               {"frame_id", "field"},
               {"pose",
                {{"position", {{"x", p[0]}, {"y", p[1]}, {"z", z}}},
                 {"orientation",
                  {{"x", 0.0}, {"y", 0.0}, {"z", std::sin(half)}, {"w", std::cos(half)}}}}}});
}

std::string log_json(const LogLine &l) {
  std::int64_t t = std::max<std::int64_t>(l.wall_ns, 0);
  return dump({{"timestamp", {{"sec", t / 1000000000}, {"nsec", t % 1000000000}}},
               {"level", int(l.level)},
               {"message", l.text},
               {"name", l.name},
               {"file", ""},
               {"line", 0},
               {"pid", l.pid},
               {"seq", l.seq}});
}

std::string registry_json(const std::vector<ComponentInfo> &cs) {
  json a = json::array();
  for (auto &c : cs)
    a.push_back(codec::to_json(c));
  return dump({{"components", a}});
}

} // namespace fb::record::msg
