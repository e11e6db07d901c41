// fb-replay's replayer. One pass finds the recording's first and last stamps; the next reads the
// messages in file order into a small heap that lets them out in log-time order (the recorder's
// threads queue them out of order by at most a batch), and each is written when due.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <queue>
#include <thread>

#include "fb/privileged.hpp"
#include "fb/record.hpp"
#include "fb/record/messages.hpp"

namespace fb::record {

namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

// Messages come out of the heap once one this much later (recording time) has been read.
constexpr std::uint64_t kReorderNs = 2'000'000'000;
constexpr auto kStepWait = std::chrono::seconds(10);

struct Pending {
  std::uint64_t t = 0, order = 0;
  std::uint16_t channel = 0;
  std::string data;
  bool operator>(const Pending &o) const { return t != o.t ? t > o.t : order > o.order; }
};

struct Target {
  std::string topic, schema;
  Type type = Type::none;
  bool selected = false;
  bool tick = false; // recorded by a lockstep recorder: the log time is the tick it was seen at
  Handle h;
};

bool chosen(const ReplayOptions &o, const std::string &topic) {
  return topic != "fb/registry" && (o.include.empty() || msg::any_glob(o.include, topic)) &&
         !msg::any_glob(o.exclude, topic);
}

Value json_value(Type t, const json &v) {
  switch (t) {
  case Type::boolean:
    return v.is_boolean() ? Value(v.get<bool>()) : Value();
  case Type::int64:
    return v.is_number_integer() ? Value(v.get<std::int64_t>()) : Value();
  case Type::float64:
    return v.is_number() ? Value(v.get<double>()) : v.is_null() ? Value(NAN) : Value();
  case Type::string:
    return v.is_string() ? Value(v.get<std::string>()) : Value();
  case Type::vector: {
    if (!v.is_array())
      return {};
    std::vector<double> out;
    for (auto &x : v)
      out.push_back(x.is_number() ? x.get<double>() : NAN);
    return out;
  }
  default:
    return {};
  }
}

PixelFormat format_of(const std::string &encoding) {
  if (encoding == "mono8")
    return PixelFormat::gray8;
  if (encoding == "rgb8")
    return PixelFormat::rgb8;
  if (encoding == "yuyv")
    return PixelFormat::yuv422;
  return encoding == "bgr8" ? PixelFormat::bgr8 : PixelFormat::none;
}

class Replayer {
public:
  Replayer(const ReplayOptions &o, Blackboard bb) : o_(o), bb_(std::move(bb)) {
    for (auto &p : bb_.daemon_info().pools)
      largest_chunk_ = std::max<std::uint64_t>(largest_chunk_, p.chunk_size);
    largest_chunk_ = std::min<std::uint64_t>(largest_chunk_, 64u << 20);
  }
  Result<ReplayReport> run(const std::atomic<bool> &stop);

private:
  Status bounds();
  Status pass(const std::atomic<bool> &stop);
  Status deliver(const Pending &p, const std::atomic<bool> &stop);
  void pace(std::uint64_t t, const std::atomic<bool> &stop);
  Status step(std::uint64_t t);
  Status before(const Pending &p, bool tick);
  Status finish();
  Status write(Target &tg, const std::string &data);
  Status write_blob(Target &tg, const json &j);
  void refuse(const Target &tg, const std::string &why);

  ReplayOptions o_;
  Blackboard bb_;
  std::uint64_t largest_chunk_ = 0; // what a decoded image may take: it is loaned one chunk
  ReplayReport r_;
  std::uint64_t first_ = 0, last_ = 0; // the recording's stamps
  std::uint64_t from_ = 0, to_ = 0;    // what --start/--end select
  std::uint64_t offset_ = 0;           // lockstep: recording time + offset = blackboard time
  Clock::time_point wall0_;
  bool stepped_ = false, group_ = false; // lockstep: a step done; a tick's messages written
  std::uint64_t stepped_t_ = 0, group_t_ = 0;
  std::map<std::uint16_t, std::string> schemas_;
  std::map<std::uint16_t, Target> targets_;
  std::map<std::uint16_t, std::uint64_t> clock_off_; // per channel: log time - blackboard time
  std::uint64_t bb_time(const mcap::Message &m) { return m.log_time - clock_off_[m.channel_id]; }
};

Status Replayer::bounds() {
  bool any = false;
  mcap::Visitor v;
  v.channel = [&](const mcap::Channel &c) { clock_off_[c.id] = msg::clock_offset(c.metadata); };
  v.message = [&](const mcap::Message &m) {
    const std::uint64_t t = bb_time(m);
    first_ = any ? std::min(first_, t) : t;
    last_ = any ? std::max(last_, t) : t;
    any = true;
  };
  auto end = mcap::scan(o_.file, v);
  if (!end)
    return end.status();
  if (!end->stopped.empty() && !end->complete)
    r_.stopped = end->stopped;
  from_ = first_ + std::uint64_t(std::llround(o_.start_s * 1e9));
  to_ = o_.end_s > 0 ? first_ + std::uint64_t(std::llround(o_.end_s * 1e9)) : last_;
  return {};
}

void Replayer::pace(std::uint64_t t, const std::atomic<bool> &stop) {
  const double rate = o_.rate > 0 ? o_.rate : o_.lockstep ? 0 : 1;
  if (rate <= 0)
    return;
  auto due = wall0_ + std::chrono::nanoseconds(std::int64_t(double(t - from_) / rate));
  while (!stop && Clock::now() < due) // stop is seen within 50 ms
    std::this_thread::sleep_until(std::min(due, Clock::now() + std::chrono::milliseconds(50)));
}

Status Replayer::step(std::uint64_t t) {
  stepped_ = true, stepped_t_ = t;
  return Privileged::step_clock_to(bb_, t + offset_, after(kStepWait));
}

Status Replayer::before(const Pending &p, bool tick) {
  if (!o_.lockstep)
    return {};
  if (tick) { // a later tick: the one written so far is complete, its step is due
    if (group_ && p.t > group_t_) {
      group_ = false;
      return step(group_t_);
    }
    return {};
  }
  return !stepped_ || p.t > stepped_t_ ? step(p.t) : Status{};
}

Status Replayer::finish() {
  if (!o_.lockstep)
    return {};
  if (group_) {
    group_ = false;
    if (auto st = step(group_t_); !st)
      return st;
  }
  return !stepped_ || to_ > stepped_t_ ? step(to_) : Status{};
}

void Replayer::refuse(const Target &tg, const std::string &why) {
  ++r_.refused;
  r_.refusals.emplace(tg.topic, why);
}

Status Replayer::write_blob(Target &tg, const json &j) {
  std::string bytes;
  if (!j.contains("data") && !j.contains("value"))
    return {Errc::invalid_argument, "no data"};
  const json &d = j.contains("data") ? j["data"] : j["value"];
  if (!d.is_string() || !msg::unbase64(d.get<std::string>(), bytes))
    return {Errc::invalid_argument, "its data is not base64"};
  BlobHeader h;
  cv::Mat img;
  if (tg.schema == "foxglove.CompressedImage") {
    // Sized from its own header before decoding: a few hundred bytes of PNG can declare
    // gigabytes of pixels. It must fit the largest chunk it could be replayed into.
    auto e =
        encoded_image_header(reinterpret_cast<const std::uint8_t *>(bytes.data()), bytes.size());
    if (!e)
      return {Errc::invalid_argument, "its image: " + e.message()};
    std::uint64_t want = std::max<std::uint64_t>(e->decoded_bytes(), 3ull * e->width * e->height);
    if (want > largest_chunk_)
      return {Errc::too_large, "its " + std::string(e->codec) + " is " + std::to_string(e->width) +
                                   "x" + std::to_string(e->height) + ": " + std::to_string(want) +
                                   " bytes decoded, more than the largest pool chunk (" +
                                   std::to_string(largest_chunk_) + ")"};
    img = cv::imdecode(cv::Mat(1, int(bytes.size()), CV_8UC1, bytes.data()), cv::IMREAD_COLOR);
    if (img.empty())
      return {Errc::invalid_argument, "its image does not decode"};
    h.width = std::uint32_t(img.cols), h.height = std::uint32_t(img.rows);
    h.stride = std::uint32_t(img.step[0]), h.format = PixelFormat::bgr8;
    bytes.assign(reinterpret_cast<const char *>(img.data), img.step[0] * img.rows);
  } else if (tg.schema == "foxglove.RawImage") {
    h.width = j.value("width", 0u), h.height = j.value("height", 0u),
    h.stride = j.value("step", 0u);
    h.format = format_of(j.value("encoding", std::string()));
  }
  if (j.contains("timestamp") && j["timestamp"].is_object())
    h.capture_ns = j["timestamp"].value("sec", std::uint64_t(0)) * 1000000000ull +
                   j["timestamp"].value("nsec", std::uint64_t(0));
  h.frame = j.value("frame", std::uint64_t(0));
  h.size = std::uint32_t(bytes.size());
  if (h.format != PixelFormat::none)
    if (auto st = validate_image(h, bytes.size()); !st)
      return st;
  auto loan = bb_.loan(tg.h, bytes.size());
  if (!loan)
    return loan.status();
  std::memcpy(loan->data().data(), bytes.data(), bytes.size());
  loan->header() = h;
  return bb_.publish(std::move(*loan));
}

Status Replayer::write(Target &tg, const std::string &data) {
  if (!tg.h.valid()) {
    auto h = bb_.declare(tg.topic, tg.type);
    if (!h)
      return h.status();
    tg.h = *h;
  }
  auto j = json::parse(data, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return {Errc::invalid_argument, "a message that is no JSON object"};
  if (tg.type == Type::blob)
    return write_blob(tg, j);
  Value v = json_value(tg.type, j.contains("value") ? j["value"] : json());
  if (std::holds_alternative<std::monostate>(v))
    return {Errc::invalid_argument, std::string("a value that is no ") + type_name(tg.type)};
  return bb_.write(tg.h, v);
}

Status Replayer::deliver(const Pending &p, const std::atomic<bool> &stop) {
  Target &tg = targets_[p.channel];
  pace(p.t, stop);
  if (stop)
    return {};
  if (auto st = before(p, tg.tick); !st)
    return st;
  if (tg.tick)
    group_ = true, group_t_ = std::max(group_t_, p.t);
  Status st;
  try { // a field of the wrong type (a hand-made or damaged file) is that message's refusal
    st = write(tg, p.data);
  } catch (const nlohmann::json::exception &e) {
    st = {Errc::invalid_argument, std::string("a malformed message: ") + e.what()};
  }
  if (!st)
    refuse(tg, st.message());
  else
    ++r_.written;
  return {};
}

Status Replayer::pass(const std::atomic<bool> &stop) {
  std::priority_queue<Pending, std::vector<Pending>, std::greater<>> heap;
  std::uint64_t order = 0, newest = 0;
  Status st;
  mcap::Visitor v;
  v.schema = [&](const mcap::Schema &s) { schemas_[s.id] = s.name; };
  v.channel = [&](const mcap::Channel &c) {
    Target &tg = targets_[c.id];
    tg.topic = c.topic;
    tg.schema = schemas_.count(c.schema_id) ? schemas_[c.schema_id] : "";
    auto t = c.metadata.count("fb.type") ? parse_type(c.metadata.at("fb.type")) : Type::none;
    tg.type = t.value_or(Type::none);
    tg.selected = tg.type != Type::none && chosen(o_, c.topic);
    tg.tick = c.metadata.count("fb.log_time") && c.metadata.at("fb.log_time") == "tick";
  };
  v.message = [&](const mcap::Message &m) {
    auto it = targets_.find(m.channel_id);
    const std::uint64_t t = bb_time(m);
    if (!st || stop || it == targets_.end() || !it->second.selected || t < from_ || t > to_)
      return;
    heap.push({t, order++, m.channel_id, std::string(m.data)});
    newest = std::max(newest, t);
    while (st && !stop && heap.top().t + kReorderNs < newest) {
      st = deliver(heap.top(), stop);
      heap.pop();
    }
  };
  if (auto end = mcap::scan(o_.file, v); !end)
    return end.status();
  while (st && !stop && !heap.empty()) {
    st = deliver(heap.top(), stop);
    heap.pop();
  }
  if (st && !stop) // the last instant's components step too
    st = finish();
  return st;
}

Result<ReplayReport> Replayer::run(const std::atomic<bool> &stop) {
  if (o_.lockstep && bb_.clock_mode() != ClockMode::external)
    return Result<ReplayReport>(Errc::invalid_argument,
                                "--lockstep: blackboard '" + bb_.blackboard_name() +
                                    "' runs on the wall clock (start fbd --clock external)");
  if (auto st = bounds(); !st)
    return st.error();
  const auto t0 = Clock::now();
  do {
    if (o_.lockstep) // recording time maps onto the blackboard's: never backwards
      offset_ = bb_.now_ns() > from_ ? bb_.now_ns() - from_ + (r_.loops ? 1'000'000 : 0) : 0;
    wall0_ = Clock::now();
    stepped_ = group_ = false;
    if (auto st = pass(stop); !st)
      return st.error();
    ++r_.loops;
  } while (o_.loop && !stop);
  r_.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return r_;
}

} // namespace

Result<ReplayReport> replay(const ReplayOptions &o, const std::atomic<bool> &stop) {
  auto bb = Blackboard::attach(o.blackboard, "fb-replay");
  if (!bb)
    return bb.error();
  Replayer r(o, std::move(*bb));
  return r.run(stop);
}

} // namespace fb::record
