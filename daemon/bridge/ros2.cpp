#include "ros2.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "dds_link.hpp"
#include "ros2_interfaces.h"

namespace fb::bridge {

namespace {
// ROS 2's default QoS (rmw_qos_profile_default): reliable, volatile, keep-last 10.
dds_qos_t *ros2_qos() {
  dds_qos_t *q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 10);
  return q;
}

const dds_topic_descriptor_t *descriptor(Ros2Topics::Kind k) {
  using K = Ros2Topics::Kind;
  switch (k) {
  case K::f64:
    return &std_msgs_msg_dds__Float64__desc;
  case K::i64:
    return &std_msgs_msg_dds__Int64__desc;
  case K::boolean:
    return &std_msgs_msg_dds__Bool__desc;
  case K::text:
    return &std_msgs_msg_dds__String__desc;
  case K::array:
    return &std_msgs_msg_dds__Float64MultiArray__desc;
  case K::pose:
    return &geometry_msgs_msg_dds__PoseStamped__desc;
  case K::image:
    return &sensor_msgs_msg_dds__Image__desc;
  case K::jpeg:
    return &sensor_msgs_msg_dds__CompressedImage__desc;
  default:
    return nullptr;
  }
}

std_msgs_msg_dds__Header_ header(std::uint64_t ns, const char *frame) {
  std_msgs_msg_dds__Header_ h;
  h.stamp.sec = std::int32_t(ns / 1000000000ull);
  h.stamp.nanosec = std::uint32_t(ns % 1000000000ull);
  h.frame_id = const_cast<char *>(frame);
  return h;
}

// sensor_msgs/image_encodings names of our pixel formats.
const char *encoding(std::uint32_t format) {
  switch (PixelFormat(format)) {
  case PixelFormat::bgr8:
    return "bgr8";
  case PixelFormat::rgb8:
    return "rgb8";
  case PixelFormat::gray8:
    return "mono8";
  case PixelFormat::yuv422:
    return "yuv422_yuy2";
  default:
    return "8UC3"; // hsv8: three 8-bit channels ROS 2 has no name for
  }
}

bool ros_token(std::string_view t) {
  if (t.empty() || std::isdigit(static_cast<unsigned char>(t[0])))
    return false;
  for (char c : t)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_')
      return false;
  return true;
}

void send(dds_entity_t writer, const void *m) {
  (void)dds_write(writer, m); // lost (no reader, a full history): the next change goes out
}

dds_sequence_uint8 bytes(const BlobSample &b) {
  return {std::uint32_t(b.size), std::uint32_t(b.size), const_cast<std::uint8_t *>(b.data), false};
}
} // namespace

Ros2Topics::Ros2Topics(dds_entity_t participant, std::string blackboard,
                       std::vector<std::string> globs,
                       std::function<void(const VariableSample &)> in)
    : participant_(participant), bb_(std::move(blackboard)), globs_(std::move(globs)),
      in_(std::move(in)) {}

bool Ros2Topics::wanted(const std::string &name) const {
  for (auto &g : globs_)
    if (dds::glob(g, name))
      return true;
  return false;
}

std::string Ros2Topics::topic_name(const std::string &blackboard, const std::string &name) {
  std::string full = blackboard + "/" + name;
  for (std::size_t at = 0; at <= full.size();) {
    std::size_t slash = full.find('/', at);
    if (slash == std::string::npos)
      slash = full.size();
    if (!ros_token(std::string_view(full).substr(at, slash - at)))
      return "";
    at = slash + 1;
  }
  return "rt/" + full;
}

Ros2Topics::Kind Ros2Topics::kind_of(const VariableSample &s) {
  if (s.blob)
    return s.blob->encoding == "jpeg"
               ? Kind::jpeg
               : (s.blob->encoding == "raw" && s.blob->format != 0 ? Kind::image : Kind::none);
  switch (s.value.index()) {
  case 1:
    return Kind::boolean;
  case 2:
    return Kind::i64;
  case 3:
    return Kind::f64;
  case 4:
    return Kind::text;
  case 5: {
    bool odometry = s.name.size() > 9 && s.name.compare(s.name.size() - 9, 9, "/odometry") == 0;
    return odometry && std::get<std::vector<double>>(s.value).size() >= 3 ? Kind::pose
                                                                          : Kind::array;
  }
  default:
    return Kind::none;
  }
}

// Made once per name: its writer and (not for images) a reader of what ROS 2 writes there.
Ros2Topics::Topic *Ros2Topics::topic(const VariableSample &s) {
  std::lock_guard lk(mu_);
  auto [it, fresh] = topics_.try_emplace(s.name);
  Topic &t = it->second;
  if (!fresh)
    return t.writer > 0 ? &t : nullptr;
  t.name = s.name;
  std::string name = topic_name(bb_, s.name);
  Kind k = kind_of(s);
  if (name.empty() || k == Kind::none) {
    std::fprintf(stderr, "fb-bridge: --ros2 leaves out '%s': %s\n", printable(s.name).c_str(),
                 name.empty() ? "ROS 2 names are letters, digits and _, not starting with a digit"
                              : "no ROS 2 message for its kind");
    return nullptr;
  }
  dds_qos_t *q = ros2_qos();
  dds_entity_t topic = dds_create_topic(participant_, descriptor(k), name.c_str(), q, nullptr);
  t.kind = k;
  t.writer = topic > 0 ? dds_create_writer(participant_, topic, q, nullptr) : topic;
  if (t.writer > 0 && k != Kind::image && k != Kind::jpeg) {
    // Not our own writes back; keyless and keep-last 10: bounded whatever a node sends.
    dds_qset_ignorelocal(q, DDS_IGNORELOCAL_PARTICIPANT);
    dds_listener_t *l = dds_create_listener(this);
    dds_lset_data_available(l, on_data);
    t.reader = dds_create_reader(participant_, topic, q, l);
    dds_delete_listener(l);
    if (t.reader < 0)
      std::fprintf(stderr, "fb-bridge: --ros2 cannot read %s: %s\n", name.c_str(),
                   dds_strretcode(t.reader));
  }
  dds_delete_qos(q);
  if (t.writer <= 0)
    std::fprintf(stderr, "fb-bridge: --ros2 cannot make %s: %s\n", name.c_str(),
                 dds_strretcode(t.writer));
  return t.writer > 0 ? &t : nullptr;
}

void Ros2Topics::publish(const VariableSample &s) {
  Topic *t = topic(s);
  if (!t)
    return;
  const Value &v = s.value;
  switch (t->kind) {
  case Kind::f64: {
    std_msgs_msg_dds__Float64_ m{std::get<double>(v)};
    send(t->writer, &m);
    break;
  }
  case Kind::i64: {
    std_msgs_msg_dds__Int64_ m{std::get<std::int64_t>(v)};
    send(t->writer, &m);
    break;
  }
  case Kind::boolean: {
    std_msgs_msg_dds__Bool_ m{std::get<bool>(v)};
    send(t->writer, &m);
    break;
  }
  case Kind::text: {
    std_msgs_msg_dds__String_ m{const_cast<char *>(std::get<std::string>(v).c_str())};
    send(t->writer, &m);
    break;
  }
  case Kind::array: {
    auto &d = const_cast<std::vector<double> &>(std::get<std::vector<double>>(v));
    std_msgs_msg_dds__MultiArrayDimension_ dim{const_cast<char *>(""), std::uint32_t(d.size()),
                                               std::uint32_t(d.size())};
    std_msgs_msg_dds__Float64MultiArray_ m;
    m.layout.dim = {1, 1, &dim, false};
    m.layout.data_offset = 0;
    m.data = {std::uint32_t(d.size()), std::uint32_t(d.size()), d.data(), false};
    send(t->writer, &m);
    break;
  }
  case Kind::pose: {
    auto &d = std::get<std::vector<double>>(v);
    geometry_msgs_msg_dds__PoseStamped_ m;
    m.header = header(s.stamp_ns, "odom");
    m.pose.position = {d[0], d[1], 0.0};
    m.pose.orientation = {0.0, 0.0, std::sin(d[2] / 2), std::cos(d[2] / 2)};
    send(t->writer, &m);
    break;
  }
  case Kind::image: {
    const BlobSample &b = *s.blob;
    sensor_msgs_msg_dds__Image_ m;
    m.header = header(b.capture_ns, "camera");
    m.height = b.height, m.width = b.width, m.step = b.stride, m.is_bigendian = 0;
    m.encoding = const_cast<char *>(encoding(b.format));
    m.data = bytes(b);
    send(t->writer, &m);
    break;
  }
  case Kind::jpeg: {
    const BlobSample &b = *s.blob;
    sensor_msgs_msg_dds__CompressedImage_ m;
    m.header = header(b.capture_ns, "camera");
    m.format = const_cast<char *>(PixelFormat(b.format) == PixelFormat::gray8
                                      ? "mono8; jpeg compressed "
                                      : "bgr8; jpeg compressed bgr8");
    m.data = bytes(b);
    send(t->writer, &m);
    break;
  }
  default:
    break;
  }
}

void Ros2Topics::on_data(dds_entity_t reader, void *self) {
  try { // nothing may leave Cyclone's listener
    static_cast<Ros2Topics *>(self)->take(reader);
  } catch (...) {
    std::fprintf(stderr, "fb-bridge: --ros2: a ROS 2 sample could not be taken in\n");
  }
}

// What a ROS 2 node wrote, as a peer's sample: the bridge's inbound checks decide.
void Ros2Topics::take(dds_entity_t reader) {
  Topic *t = nullptr;
  {
    std::lock_guard lk(mu_);
    for (auto &[n, x] : topics_)
      if (x.reader == reader)
        t = &x;
  }
  if (!t)
    return;
  void *samples[16] = {};
  dds_sample_info_t info[16];
  int n = dds_take(reader, samples, info, 16, 16);
  for (int i = 0; i < n; ++i) {
    if (!info[i].valid_data)
      continue;
    VariableSample s;
    s.blackboard = "ros2";
    s.origin = "ros2:" + topic_name(bb_, t->name);
    s.name = t->name;
    s.from_ros2 = true;
    const void *p = samples[i];
    switch (t->kind) {
    case Kind::f64:
      s.value = static_cast<const std_msgs_msg_dds__Float64_ *>(p)->data;
      break;
    case Kind::i64:
      s.value = std::int64_t(static_cast<const std_msgs_msg_dds__Int64_ *>(p)->data);
      break;
    case Kind::boolean:
      s.value = static_cast<const std_msgs_msg_dds__Bool_ *>(p)->data;
      break;
    case Kind::text: {
      const char *d = static_cast<const std_msgs_msg_dds__String_ *>(p)->data;
      s.value = std::string(d ? d : "");
      break;
    }
    case Kind::array: {
      auto &d = static_cast<const std_msgs_msg_dds__Float64MultiArray_ *>(p)->data;
      s.value = std::vector<double>(d._buffer, d._buffer + d._length);
      break;
    }
    case Kind::pose: {
      auto &m = static_cast<const geometry_msgs_msg_dds__PoseStamped_ *>(p)->pose;
      double yaw = 2 * std::atan2(m.orientation.z, m.orientation.w);
      s.value = std::vector<double>{m.position.x, m.position.y, yaw};
      break;
    }
    default:
      continue;
    }
    s.seq = ++t->seq_in; // only this listener's thread takes from this reader
    in_(s);
  }
  if (n > 0)
    dds_return_loan(reader, samples, n);
}

} // namespace fb::bridge
