// fb-bridge --ros2 as a ROS 2 node sees it: a raw Cyclone participant on the bridge's domain with
// the types idlc compiled from ROS 2's own .msg files (daemon/bridge/ros2/interfaces/, via
// msg2idl.py), ROS 2's default QoS, and DDS's built-in publication topic for what goes on the
// wire (topic and type names, QoS). No ROS 2 install here: what rmw_cyclonedds expects is
// spelled out below (rt/ prefix, pkg::msg::dds_::Name_).
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "bridge_util.hpp"
#include "dds_link.hpp"
#include "ros2_interfaces.h"

using namespace fb;
using namespace fbtest;
using namespace std::chrono_literals;

namespace {

dds_qos_t *ros2_default_qos() {
  dds_qos_t *q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 10);
  return q;
}

// A ROS 2 node's view: one reader or writer per topic, as rmw_cyclonedds makes them.
class RosNode {
public:
  RosNode() {
    dds::Options o;
    o.loopback = true;
    o.domain = std::uint32_t(std::stoi(domain()));
    link_ = dds::open(o).value();
  }
  ~RosNode() { dds_delete(link_.participant); }
  dds_entity_t reader(const std::string &topic, const dds_topic_descriptor_t &d) {
    return endpoint(topic, d, false);
  }
  dds_entity_t writer(const std::string &topic, const dds_topic_descriptor_t &d) {
    return endpoint(topic, d, true);
  }
  // The first valid sample of T on r, copied out (keep writing on the far side meanwhile).
  template <class T> bool take(dds_entity_t r, T &out) {
    void *p[1] = {};
    dds_sample_info_t info[1];
    int n = dds_take(r, p, info, 1, 1);
    bool got = n > 0 && info[0].valid_data;
    if (got)
      out = *static_cast<T *>(p[0]);
    if (n > 0)
      dds_return_loan(r, p, n);
    return got;
  }
  // What the bridge's writers announce: topic name -> type name (DCPSPublication).
  std::map<std::string, std::string> publications() {
    std::map<std::string, std::string> out;
    if (!pubs_)
      pubs_ =
          dds_create_reader(link_.participant, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
    void *p[64] = {};
    dds_sample_info_t info[64];
    int n = dds_read(pubs_, p, info, 64, 64);
    for (int i = 0; i < n; ++i)
      if (info[i].valid_data) {
        auto *e = static_cast<dds_builtintopic_endpoint_t *>(p[i]);
        out[e->topic_name] = e->type_name;
      }
    if (n > 0)
      dds_return_loan(pubs_, p, n);
    return out;
  }

private:
  dds_entity_t endpoint(const std::string &topic, const dds_topic_descriptor_t &d, bool w) {
    dds_qos_t *q = ros2_default_qos();
    dds_entity_t t = dds_create_topic(link_.participant, &d, topic.c_str(), q, nullptr);
    dds_entity_t e = w ? dds_create_writer(link_.participant, t, q, nullptr)
                       : dds_create_reader(link_.participant, t, q, nullptr);
    dds_delete_qos(q);
    return e;
  }
  dds::Link link_;
  dds_entity_t pubs_ = 0;
};

} // namespace

// The type names rmw_cyclonedds uses on the wire, for the messages msg2idl.py made.
TEST(Ros2, TypesHaveRosidlsDdsNames) {
  EXPECT_STREQ(std_msgs_msg_dds__Float64__desc.m_typename, "std_msgs::msg::dds_::Float64_");
  EXPECT_STREQ(std_msgs_msg_dds__Float64MultiArray__desc.m_typename,
               "std_msgs::msg::dds_::Float64MultiArray_");
  EXPECT_STREQ(geometry_msgs_msg_dds__PoseStamped__desc.m_typename,
               "geometry_msgs::msg::dds_::PoseStamped_");
  EXPECT_STREQ(sensor_msgs_msg_dds__CompressedImage__desc.m_typename,
               "sensor_msgs::msg::dds_::CompressedImage_");
  // The layout is ROS 2's: Header { builtin_interfaces/Time { int32 sec; uint32 nanosec };
  // string frame_id } first in a stamped message.
  sensor_msgs_msg_dds__Image_ img{};
  static_assert(sizeof(img.header.stamp.sec) == 4 && sizeof(img.header.stamp.nanosec) == 4);
  EXPECT_EQ(offsetof(sensor_msgs_msg_dds__Image_, header), 0u);
}

// Published variables appear as rt/<blackboard>/<name> with ROS 2 types and values; a ROS 2
// write lands only where --allow-write permits, and is counted where it does not.
TEST(Ros2, VariablesAreRos2TopicsAndRos2WritesAreChecked) {
  Fbd a;
  ASSERT_TRUE(a.ready());
  auto bb = a.attach("robot");
  ASSERT_TRUE(bb.set("Head/pan", 0.25));
  ASSERT_TRUE(bb.set("Robot/name", std::string("nao")));
  ASSERT_TRUE(bb.set("Walk/odometry", std::vector<double>{1.0, 2.0, 0.5}));
  ASSERT_TRUE(bb.set("Remote/goal", 1.0));
  ASSERT_TRUE(bb.set("Bad-name/x", 1.0));
  BridgeProc pb(a.name(), {"--publish", "*", "--ros2", "--allow-write", "Remote/*"});
  RosNode ros;
  const std::string rt = "rt/" + a.name() + "/";
  dds_entity_t pan = ros.reader(rt + "Head/pan", std_msgs_msg_dds__Float64__desc);
  dds_entity_t name = ros.reader(rt + "Robot/name", std_msgs_msg_dds__String__desc);
  dds_entity_t odo = ros.reader(rt + "Walk/odometry", geometry_msgs_msg_dds__PoseStamped__desc);
  ASSERT_GT(pan, 0);
  // Volatile, as ROS 2's default: each poll writes again until the node has a sample.
  std_msgs_msg_dds__Float64_ p{};
  EXPECT_TRUE(eventually(
      [&] {
        (void)bb.set("Head/pan", 0.25);
        return ros.take(pan, p);
      },
      20s))
      << pb.log();
  EXPECT_EQ(p.data, 0.25);
  std_msgs_msg_dds__String_ s{};
  EXPECT_TRUE(eventually(
      [&] {
        (void)bb.set("Robot/name", std::string("nao"));
        return ros.take(name, s);
      },
      10s));
  geometry_msgs_msg_dds__PoseStamped_ pose{};
  EXPECT_TRUE(eventually(
      [&] {
        (void)bb.set("Walk/odometry", std::vector<double>{1.0, 2.0, 0.5});
        return ros.take(odo, pose);
      },
      10s));
  EXPECT_EQ(pose.pose.position.x, 1.0);
  EXPECT_EQ(pose.pose.position.y, 2.0);
  EXPECT_NEAR(2 * std::atan2(pose.pose.orientation.z, pose.pose.orientation.w), 0.5, 1e-9);
  auto pubs = ros.publications();
  EXPECT_EQ(pubs[rt + "Head/pan"], "std_msgs::msg::dds_::Float64_");
  EXPECT_EQ(pubs[rt + "Robot/name"], "std_msgs::msg::dds_::String_");
  EXPECT_EQ(pubs[rt + "Walk/odometry"], "geometry_msgs::msg::dds_::PoseStamped_");
  EXPECT_EQ(pubs.count(rt + "Bad-name/x"), 0u) << "ROS 2 cannot spell it";
  EXPECT_NE(pb.log().find("--ros2 leaves out 'Bad-name/x'"), std::string::npos) << pb.log();
  // A ROS 2 node writes: allowed lands (as the bridge's write), not allowed is counted.
  dds_entity_t goal = ros.writer(rt + "Remote/goal", std_msgs_msg_dds__Float64__desc);
  dds_entity_t hack = ros.writer(rt + "Head/pan", std_msgs_msg_dds__Float64__desc);
  const double rejected = num(bb, "Bridge/rejected");
  EXPECT_TRUE(eventually(
      [&] {
        std_msgs_msg_dds__Float64_ g{3.5}, h{9.0};
        (void)dds_write(goal, &g);
        (void)dds_write(hack, &h);
        return num(bb, "Remote/goal") == 3.5 && num(bb, "Bridge/rejected") > rejected;
      },
      20s))
      << pb.log();
  EXPECT_EQ(bb.get("Remote/goal")->writer, "fb-bridge");
  EXPECT_EQ(num(bb, "Head/pan"), 0.25) << "not in --allow-write";
}

// The camera as a ROS 2 image: CompressedImage with --image jpeg (what rqt_image_view and
// Foxglove decode), its header stamped with the capture time.
TEST(Ros2, TheCameraIsACompressedImage) {
  Fbd a;
  ASSERT_TRUE(a.ready());
  auto bb = a.attach("robot");
  auto h = bb.declare("Camera/image", Type::blob).value();
  auto frame = [&](std::uint64_t k) {
    auto loan = bb.loan(h, 64 * 48 * 3).value();
    std::memset(loan.data().data(), 100, loan.data().size());
    loan.header() =
        BlobHeader{64 * 48 * 3, 64, 48, 64 * 3, PixelFormat::bgr8, 0, 2'000'000'000ull + k, k};
    return bb.publish(std::move(loan)).ok();
  };
  ASSERT_TRUE(frame(1));
  BridgeProc pb(a.name(), {"--publish", "Camera/*", "--ros2", "Camera/*"});
  RosNode ros;
  dds_entity_t cam =
      ros.reader("rt/" + a.name() + "/Camera/image", sensor_msgs_msg_dds__CompressedImage__desc);
  void *p[1] = {};
  dds_sample_info_t info[1];
  int n = 0;
  std::uint64_t k = 2;
  ASSERT_TRUE(eventually(
      [&] {
        (void)frame(k++);
        n = dds_take(cam, p, info, 1, 1);
        if (n > 0 && !info[0].valid_data)
          dds_return_loan(cam, p, n), n = 0;
        return n > 0;
      },
      20s))
      << pb.log();
  auto *m = static_cast<sensor_msgs_msg_dds__CompressedImage_ *>(p[0]);
  EXPECT_EQ(m->header.stamp.sec, 2);
  EXPECT_STREQ(m->format, "bgr8; jpeg compressed bgr8");
  cv::Mat jpeg(1, int(m->data._length), CV_8UC1, m->data._buffer);
  cv::Mat img = cv::imdecode(jpeg, cv::IMREAD_COLOR);
  EXPECT_EQ(img.cols, 64);
  EXPECT_EQ(img.rows, 48);
  dds_return_loan(cam, p, n);
}
