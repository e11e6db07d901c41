// What a recorded message looks like: the JSON Schemas of the channels and the JSON of a sample,
// an image (Foxglove's CompressedImage or RawImage) and the component registry.
#pragma once

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "fb/activation.hpp"
#include "fb/blackboard.hpp"
#include "fb/log.hpp"
#include "fb/mcap.hpp"

namespace fb::record::msg {

// Schema ids, fixed: every recording carries all of them.
enum SchemaId : std::uint16_t {
  kBool = 1,
  kInt64,
  kFloat64,
  kString,
  kVector,
  kBlob,
  kCompressedImage,
  kRawImage,
  kRegistry,
  kPoseInFrame,
  kLog,
  kSceneUpdate,
  kFrameTransform,
};
std::vector<mcap::Schema> schemas();
// The schema a variable of type t is recorded with (images: by the recorder's image choice).
std::uint16_t schema_for(Type t, bool image, bool jpeg);

// {"value":V,"seq":N,"stamp_ns":T,"writer":"W"} (NaN and infinities as null).
std::string sample_json(const Sample &s);
// An image as foxglove.CompressedImage (jpeg) or foxglove.RawImage, with the blackboard's seq,
// writer and frame beside Foxglove's fields; a blob that is no image as fb.Blob. Empty when the
// header does not describe the bytes (validate_image): such a frame is not recorded.
std::string blob_json(const BlobView &v, const std::string &writer, bool jpeg, int quality);
// An image's pixels as JPEG (false: no image, or its header does not describe its bytes), and
// the foxglove.CompressedImage JSON of those bytes: what blob_json makes, in two steps for a
// caller that keeps the JPEG too (fb-web sends it to browsers as it is).
bool encode_jpeg(const BlobView &v, int quality, std::vector<unsigned char> &out);
std::string jpeg_json(const BlobView &v, const std::string &writer,
                      const std::vector<unsigned char> &jpeg);
// The registry as {"components":[...]}, each as fb::codec::to_json(ComponentInfo) writes it.
std::string registry_json(const std::vector<ComponentInfo> &cs);
// A simulator's ground truth ([x, y, theta] of the robot, or [x, y, z] of the ball) as
// foxglove.PoseInFrame in the frame "field", for Foxglove's 3D panel, stamped at the write plus
// epoch_off (epoch minus the blackboard's clock); empty if too short.
std::string pose_json(const Sample &s, bool yaw, std::uint64_t epoch_off = 0);
// The 3D scene for Foxglove's 3D panel: the field (9 x 6 m, its lines), the robot (a Nao-sized
// box at [x, y, theta]) and the ball (a 65 mm sphere at [x, y]) as foxglove.SceneUpdate entities
// in the frame "field"; and the robot's own frame as a foxglove.FrameTransform field -> robot.
// Either may be null (not known yet); t_ns is epoch time.
std::string scene_json(const std::vector<double> *robot, const std::vector<double> *ball,
                       std::uint64_t t_ns);
std::string transform_json(const std::vector<double> &robot, std::uint64_t t_ns);
inline constexpr const char *kSceneTopic = "fb/scene";
inline constexpr const char *kTransformTopic = "fb/tf";

// A line of the blackboard's log as foxglove.Log (timestamp: its wall clock; level: 1 debug ..
// 5 fatal; message, name; file and line empty), with its pid and the log's seq beside.
std::string log_json(const LogLine &l);
// The topics of the log and the registry, in a recording and on the live endpoint.
inline constexpr const char *kLogTopic = "fb/log";
inline constexpr const char *kRegistryTopic = "fb/registry";

// Whether name matches one of the globs (fnmatch: *, ?, [..]): --include and --exclude.
bool any_glob(const std::vector<std::string> &globs, const std::string &name);

std::string base64(const unsigned char *p, std::size_t n);
// The bytes of base64 text; false on a character outside the alphabet or a bad length.
bool unbase64(std::string_view s, std::string &out);

// A channel's "fb.clock_offset_ns": its messages' log time minus the blackboard's clock (log
// times are epoch nanoseconds, so Foxglove shows the date; 0 in files from before it was kept).
inline constexpr const char *kClockOffset = "fb.clock_offset_ns";
std::uint64_t clock_offset(const mcap::StringMap &channel_metadata);

} // namespace fb::record::msg
