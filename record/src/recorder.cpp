// fb-record's recorder. Threads: the main loop finds new variables (and registry changes) every
// 100 ms; WaitSet workers (128 variables each, and one per blob, whose encoding takes
// milliseconds) read each write as it happens and queue its message; the writer thread alone
// owns the MCAP file. Nothing here ever waits on a blackboard writer: reads never block, and a
// write the recorder could not read before the next one replaced it is counted as dropped, by
// the gap in the variable's seq.
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <ctime>
#include <deque>
#include <mutex>
#include <optional>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <thread>
#include <tuple>
#include <unistd.h>

#include "fb/follower.hpp"
#include "fb/privileged.hpp"
#include "fb/record.hpp"
#include "fb/record/messages.hpp"

namespace fb::record {

bool selected(const Options &o, const std::string &name) {
  bool in = o.include.empty() ? name.rfind("sys/", 0) != 0 : msg::any_glob(o.include, name);
  return in && !msg::any_glob(o.exclude, name);
}

namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

constexpr auto kScanEvery = 100ms;
// A chunk ends at least this often, so a recorder killed with -9 loses at most this much.
constexpr auto kChunkEvery = 1s;
// Messages waiting for the writer beyond this are dropped (and counted), never buffered on.
constexpr std::size_t kQueueBytes = 256u << 20;
using msg::kRegistryTopic;

struct Var {
  Handle h;
  std::string name;
  Type type = Type::none;
  std::uint16_t channel = 0;
  std::uint16_t pose_channel = 0;  // sim/robot, sim/ball: also as foxglove.PoseInFrame
  bool yaw = false;                // sim/robot: [x, y, theta]
  std::uint64_t last_seq = 0;      // its worker's alone
  std::uint64_t last_image_ns = 0; // its worker's alone
  std::atomic<std::uint64_t> messages{0}, dropped{0}, pose_messages{0};
  std::atomic<bool> gone{false};
};

struct Item {
  bool is_channel = false;
  mcap::Channel ch;
  std::uint16_t channel = 0;
  std::uint32_t seq = 0;
  std::uint64_t t = 0;
  std::string data;
  std::optional<Sample> sample; // a scalar's read: the writer thread makes its JSON
  Var *var = nullptr;
};

class Recorder {
public:
  Recorder(const Options &o, Blackboard bb, mcap::Writer w)
      : o_(o), bb_(std::move(bb)), w_(std::move(w)), follower_(bb_, hooks()) {}
  Result<Report> run(const std::atomic<bool> &stop, const std::function<void()> &started);

private:
  Result<std::string> loop_wall(const std::atomic<bool> &stop);
  Result<std::string> loop_lockstep(const std::atomic<bool> &stop,
                                    const std::function<void()> &started);
  bool duration_over() const;
  class Reader; // a Follower worker: reads each write as it comes
  Follower::Hooks hooks();
  Follower::Lane add(const VarInfo &v, Handle h);
  Var &var_of(Handle h);
  void take(Var &v, std::vector<Item> &out);
  void push(Item &&it);
  void hand_over(std::vector<Item> &items, bool block);
  void write_loop();
  void write_item(Item &it); // the writer thread's
  void write_scene(const Item &it, std::uint64_t t);
  void registry();
  void take_log(); // the log's new lines, on the main thread
  void warn_drops();
  Report report(const std::string &ended);

  Options o_;
  Blackboard bb_;
  mcap::Writer w_;
  std::deque<Var> vars_; // stable addresses; grown by the main thread only
  std::mutex vm_;        // by_handle_: the main thread adds, the workers look up
  std::map<std::pair<std::uint32_t, std::uint32_t>, Var *> by_handle_; // index, gen
  std::uint16_t next_channel_ = 1, registry_channel_ = 0, log_channel_ = 0;
  std::uint16_t scene_channel_ = 0, tf_channel_ = 0; // with the first of sim/robot, sim/ball
  std::optional<std::vector<double>> robot_, ball_;  // the writer thread's: the scene's state
  std::uint64_t scene_messages_ = 0, tf_messages_ = 0;
  std::optional<LogReader> log_; // the lines from the recording's start (selected(kLogTopic))
  std::string last_registry_;
  Clock::time_point start_ = Clock::now();
  // The blackboard's time when recording began (no log time is earlier: the file spans the
  // recording), and epoch minus blackboard time then (log time = blackboard time + it).
  std::uint64_t bb_start_ = 0, epoch_off_ = 0;
  std::atomic<bool> said_priority_{false};
  std::uint64_t tick_ns_ = 0; // lockstep: the tick being recorded (every message's log time)
  std::mutex qm_;
  std::condition_variable qcv_;
  std::deque<Item> q_;
  std::size_t q_bytes_ = 0;
  bool q_done_ = false;
  Status write_error_;
  std::uint64_t warned_dropped_ = 0;
  std::uint64_t registry_messages_ = 0; // the writer thread's (read once it is joined)
  std::uint64_t log_messages_ = 0;      // the writer thread's too
  Follower follower_;                   // last: its workers use all of the above
};

void Recorder::push(Item &&it) {
  std::vector<Item> one;
  one.push_back(std::move(it));
  hand_over(one, true);
}

// A reader never waits for the queue's lock (its holder may be the nicer writer thread, which
// would then hold up every reader: priority inversion): what it cannot hand over now it keeps
// for its next wake, unless that grows past a bound.
void Recorder::hand_over(std::vector<Item> &items, bool block) {
  if (items.empty())
    return;
  std::unique_lock lk(qm_, std::defer_lock);
  if (block || items.size() > 100000)
    lk.lock();
  else if (!lk.try_lock())
    return;
  for (auto &it : items) {
    const std::size_t bytes = it.data.size() + (it.sample ? sizeof(Sample) : 0);
    if (!it.is_channel && q_bytes_ + bytes > kQueueBytes) {
      if (it.var)
        ++it.var->dropped;
      continue;
    }
    q_bytes_ += bytes;
    q_.push_back(std::move(it));
  }
  items.clear();
  lk.unlock();
  qcv_.notify_one();
}

// The threads that only read variables must run the moment a write wakes them; the image encoder
// and the file writer can wait a little. A nicer calling thread lets the readers preempt it (the
// blackboard keeps only the last value: a reader that waits a period loses a write).
void lower_priority() {
  (void)setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 10); // refused: same priority, fine
}

// A scalar reader's only job is to read each write before the next one: where the process has
// the right (root, CAP_SYS_NICE, an rtprio limit), it runs at the lowest real-time priority, so a
// busy machine's ordinary processes cannot keep it from its microseconds of work; else as is.
bool raise_priority() {
  sched_param sp{};
  sp.sched_priority = 1;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
}

void Recorder::write_loop() {
  lower_priority();
  auto last_chunk = Clock::now();
  while (true) {
    std::deque<Item> batch;
    bool done;
    {
      std::unique_lock lk(qm_);
      qcv_.wait_for(lk, kScanEvery, [&] { return !q_.empty() || q_done_; });
      batch.swap(q_);
      q_bytes_ = 0;
      done = q_done_;
    }
    for (auto &it : batch)
      write_item(it);
    if (Clock::now() - last_chunk >= kChunkEvery) {
      if (auto st = w_.flush(); !st && write_error_)
        write_error_ = st;
      last_chunk = Clock::now();
    }
    if (done && batch.empty())
      return;
  }
}

void Recorder::write_item(Item &it) {
  auto keep = [&](const Status &st) {
    if (!st && write_error_)
      write_error_ = st;
    return st.ok();
  };
  if (it.is_channel) {
    keep(w_.add_channel(it.ch));
    return;
  }
  if (it.sample) // here, not in the reader: the reader's only job is not to miss a write
    it.data = msg::sample_json(*it.sample);
  const std::uint64_t t = std::max(it.t, bb_start_) + epoch_off_;
  if (!keep(w_.write(it.channel, it.seq, t, t, it.data)))
    return;
  if (!it.var) {
    registry_messages_ += it.channel == registry_channel_;
    log_messages_ += log_channel_ && it.channel == log_channel_;
    return;
  }
  ++it.var->messages;
  if (it.var->pose_channel && it.sample) { // the same write again, as a pose for Foxglove's 3D
    std::string pose = msg::pose_json(*it.sample, it.var->yaw, epoch_off_);
    if (!pose.empty() && keep(w_.write(it.var->pose_channel, it.seq, t, t, pose)))
      ++it.var->pose_messages;
    write_scene(it, t);
  }
}

// sim/robot or sim/ball moved: the 3D scene again, and the robot's frame.
void Recorder::write_scene(const Item &it, std::uint64_t t) {
  auto *v = std::get_if<std::vector<double>>(&it.sample->value);
  if (!v || !scene_channel_)
    return;
  (it.var->yaw ? robot_ : ball_) = *v;
  std::string scene = msg::scene_json(robot_ ? &*robot_ : nullptr, ball_ ? &*ball_ : nullptr, t);
  if (w_.write(scene_channel_, it.seq, t, t, scene))
    ++scene_messages_;
  if (std::string tf = it.var->yaw ? msg::transform_json(*v, t) : std::string();
      !tf.empty() && w_.write(tf_channel_, it.seq, t, t, tf))
    ++tf_messages_;
}

// On the main thread: a variable to record (new, or declared again: a new channel of its name).
Follower::Lane Recorder::add(const VarInfo &v, Handle h) {
  Var &var = vars_.emplace_back();
  var.h = h, var.name = v.name, var.type = v.type, var.channel = next_channel_++;
  {
    std::lock_guard lk(vm_);
    by_handle_[{h.index, h.gen}] = &var;
  }
  bool image = v.type == Type::blob; // decided per frame; the channel says what it carries
  if (image) {
    auto view = bb_.view(h);
    image = !view || view->header().format != PixelFormat::none;
  }
  Item it;
  it.is_channel = true;
  it.ch = {var.channel,
           msg::schema_for(v.type, image, o_.jpeg),
           v.name,
           "json",
           {{"fb.type", type_name(v.type)},
            {"fb.log_time", o_.lockstep_hz > 0 ? "tick" : "write"},
            {msg::kClockOffset, std::to_string(epoch_off_)}}};
  push(std::move(it));
  if (v.type == Type::vector && (v.name == "sim/robot" || v.name == "sim/ball")) {
    var.pose_channel = next_channel_++, var.yaw = v.name == "sim/robot";
    Item pose;
    pose.is_channel = true;
    pose.ch = {var.pose_channel,
               msg::kPoseInFrame,
               v.name + "/pose",
               "json",
               {{msg::kClockOffset, std::to_string(epoch_off_)}}};
    push(std::move(pose));
    if (!scene_channel_) { // the 3D scene and the robot's frame, once
      scene_channel_ = next_channel_++, tf_channel_ = next_channel_++;
      for (auto [id, schema, topic] :
           {std::tuple{scene_channel_, msg::kSceneUpdate, msg::kSceneTopic},
            std::tuple{tf_channel_, msg::kFrameTransform, msg::kTransformTopic}}) {
        Item ch;
        ch.is_channel = true;
        ch.ch = {id, schema, topic, "json", {{msg::kClockOffset, std::to_string(epoch_off_)}}};
        push(std::move(ch));
      }
    }
  }
  if (o_.lockstep_hz > 0)
    return Follower::Lane::none; // the lockstep loop reads every variable itself, each tick
  // A blob's encoding takes milliseconds: each has a worker of its own, below the others.
  return v.type == Type::blob ? Follower::Lane::alone : Follower::Lane::shared;
}

Var &Recorder::var_of(Handle h) {
  std::lock_guard lk(vm_);
  return *by_handle_.at({h.index, h.gen});
}

class Recorder::Reader : public Follower::Worker {
public:
  Reader(Recorder &r, bool blob) : r_(r), blob_(blob) {}
  void started() override {
    if (blob_)
      lower_priority();
    else if (!raise_priority() && !r_.said_priority_.exchange(true))
      std::fprintf(stderr, "fb-record: readers at normal priority (no right to SCHED_FIFO): on a "
                           "busy machine a write may be dropped (counted)\n");
  }
  bool changed(Handle h) override {
    Var &v = r_.var_of(h);
    r_.take(v, out_);
    return !v.gone;
  }
  Deadline woke(const std::vector<Handle> &) override {
    r_.hand_over(out_, false);
    return after(kScanEvery);
  }
  void ended(const std::vector<Handle> &mine) override {
    for (Handle h : mine) // the last value of each, however the recording ends
      if (Var &v = r_.var_of(h); !v.gone)
        r_.take(v, out_);
    r_.hand_over(out_, true);
  }

private:
  Recorder &r_;
  bool blob_;
  std::vector<Item> out_;
};

Follower::Hooks Recorder::hooks() {
  return {
      .select = [this](const VarInfo &v) { return selected(o_, v.name) && v.type != Type::none; },
      .added = [this](const VarInfo &v, Handle h) { return add(v, h); },
      .make_worker =
          [this](Follower::Lane lane) {
            return std::make_unique<Reader>(*this, lane == Follower::Lane::alone);
          }};
}

void Recorder::take(Var &v, std::vector<Item> &out) {
  auto s = bb_.read(v.h);
  if (!s) {
    if (s.code() == Errc::removed)
      v.gone = true;
    return;
  }
  if (s->seq == 0 || s->seq == v.last_seq)
    return;
  if (v.last_seq && s->seq == v.last_seq + 2 && v.type != Type::blob) {
    // One write late (the reader was not scheduled in time): the blackboard's second buffer
    // still holds the write in between, unless a third began meanwhile.
    if (auto before = Privileged::read_before(bb_, v.h); before && before->seq == v.last_seq + 1) {
      Item b;
      b.channel = v.channel, b.var = &v, b.seq = std::uint32_t(before->seq);
      b.t = o_.lockstep_hz > 0 ? tick_ns_ : before->stamp_ns;
      v.last_seq = before->seq;
      b.sample = std::move(*before);
      out.push_back(std::move(b));
    }
  }
  if (v.last_seq && s->seq > v.last_seq + 1)
    v.dropped += s->seq - v.last_seq - 1;
  v.last_seq = s->seq;
  Item it;
  it.channel = v.channel, it.var = &v, it.seq = std::uint32_t(s->seq);
  it.t = o_.lockstep_hz > 0 ? tick_ns_ : s->stamp_ns;
  if (v.type != Type::blob) {
    it.sample = std::move(*s);
    out.push_back(std::move(it));
    return;
  }
  if (o_.image_hz > 0 && v.last_image_ns &&
      double(s->stamp_ns - v.last_image_ns) < 1e9 / o_.image_hz)
    return; // over the --image-hz cap: skipped on purpose, not dropped
  auto view = bb_.view(v.h);
  if (!view)
    return;
  v.last_image_ns = s->stamp_ns;
  it.t = o_.lockstep_hz > 0 ? tick_ns_ : view->stamp_ns();
  it.seq = std::uint32_t(view->seq());
  it.data = msg::blob_json(*view, view->seq() == s->seq ? s->writer : "", o_.jpeg, o_.jpeg_quality);
  if (view->seq() > v.last_seq) { // a newer frame came between the two reads
    v.dropped += view->seq() - v.last_seq - 1;
    v.last_seq = view->seq();
  }
  if (!it.data.empty())
    out.push_back(std::move(it));
}

void Recorder::registry() {
  std::string j = msg::registry_json(components(bb_));
  if (j == last_registry_)
    return;
  last_registry_ = j;
  Item it;
  it.channel = registry_channel_, it.t = bb_.now_ns(), it.data = std::move(j);
  push(std::move(it));
}

void Recorder::take_log() {
  if (!log_)
    return;
  for (auto &l : log_->poll()) {
    Item it;
    it.channel = log_channel_, it.t = l.bb_ns, it.data = msg::log_json(l);
    push(std::move(it));
  }
}

void Recorder::warn_drops() {
  std::uint64_t total = 0;
  std::string which;
  for (auto &v : vars_)
    if (std::uint64_t d = v.dropped) {
      total += d;
      which += " " + v.name + " " + std::to_string(d);
    }
  if (total > warned_dropped_)
    std::fprintf(stderr, "fb-record: dropped so far: %llu (%s )\n", (unsigned long long)total,
                 which.c_str() + 1);
  warned_dropped_ = total;
}

bool Recorder::duration_over() const {
  return o_.duration_s > 0 && Clock::now() - start_ >= std::chrono::duration<double>(o_.duration_s);
}

Result<std::string> Recorder::loop_wall(const std::atomic<bool> &stop) {
  auto last_warn = start_;
  while (!stop) {
    if (!bb_.alive())
      return std::string(kEndedGone);
    follower_.scan();
    registry();
    take_log();
    if (Clock::now() - last_warn >= 1s)
      warn_drops(), last_warn = Clock::now();
    if (duration_over())
      return std::string("duration");
    // The period of looking for new variables, cut short by fbd's death.
    if (!bb_.wait_gone(after(kScanEvery)))
      return std::string(kEndedGone);
  }
  return std::string("stopped");
}

// Last within each tick: every component due then has written when this reads.
constexpr int kRecorderOrder = 1 << 30;

Result<std::string> Recorder::loop_lockstep(const std::atomic<bool> &stop,
                                            const std::function<void()> &started) {
  Periodic p;
  p.hz = o_.lockstep_hz, p.lockstep = true, p.order = kRecorderOrder;
  auto sub = bb_.subscribe_periodic(p);
  if (!sub)
    return sub.error();
  if (started)
    started();
  auto last_warn = start_;
  std::vector<Item> pending;
  std::string ended = "stopped";
  while (!stop) {
    auto tick = sub->wait(after(kScanEvery));
    if (!tick) {
      ended = kEndedGone;
      break;
    }
    if (*tick) { // between ticks nothing is read: a write then belongs to the next tick
      tick_ns_ = sub->tick_ns();
      follower_.scan();
      for (auto &v : vars_)
        if (!v.gone)
          take(v, pending);
      hand_over(pending, false);
      registry();
      take_log();
      sub->ack();
    }
    if (Clock::now() - last_warn >= 1s)
      warn_drops(), last_warn = Clock::now();
    if (duration_over()) {
      ended = "duration";
      break;
    }
  }
  hand_over(pending, true);
  return ended;
}

Result<Report> Recorder::run(const std::atomic<bool> &stop, const std::function<void()> &started) {
  // Taken once, before any channel: every channel carries it, so a file cut short by kill -9
  // still maps back onto the blackboard's clock (fb-replay --lockstep, fb-record info).
  bb_start_ = bb_.now_ns();
  epoch_off_ = std::uint64_t(wall_clock_ns()) - bb_start_;
  for (auto &s : msg::schemas())
    if (auto st = w_.add_schema(s); !st)
      return st.error();
  registry_channel_ = next_channel_++;
  Item reg;
  reg.is_channel = true;
  reg.ch = {registry_channel_,
            msg::kRegistry,
            kRegistryTopic,
            "json",
            {{msg::kClockOffset, std::to_string(epoch_off_)}}};
  push(std::move(reg));
  if (selected(o_, msg::kLogTopic)) {
    log_.emplace(bb_, LogReader::From::end);
    log_channel_ = next_channel_++;
    Item lg;
    lg.is_channel = true;
    lg.ch = {log_channel_,
             msg::kLog,
             msg::kLogTopic,
             "json",
             {{msg::kClockOffset, std::to_string(epoch_off_)}}};
    push(std::move(lg));
  }
  std::thread writer([this] { write_loop(); });
  start_ = Clock::now();
  Result<std::string> ended = std::string("stopped");
  if (o_.lockstep_hz > 0) {
    ended = loop_lockstep(stop, started);
  } else {
    if (started)
      started();
    ended = loop_wall(stop);
  }
  take_log(); // the last scan period's lines
  follower_.stop();
  {
    std::lock_guard lk(qm_);
    q_done_ = true;
  }
  qcv_.notify_one();
  writer.join();
  Report r = report(ended.value_or("failed"));
  r.seconds = std::chrono::duration<double>(Clock::now() - start_).count();
  mcap::StringMap meta{{"blackboard", bb_.blackboard_name()},
                       {"clock", bb_.clock_mode() == ClockMode::external ? "external" : "wall"},
                       {"ended", r.ended},
                       {"lockstep_hz", std::to_string(o_.lockstep_hz)},
                       {"dropped", std::to_string(r.dropped)}};
  for (auto &c : r.channels)
    meta["dropped/" + c.topic] = std::to_string(c.dropped);
  Status st = ended ? write_error_ : ended.status();
  if (st)
    st = w_.add_metadata("fb-record", meta);
  if (st)
    st = w_.close();
  if (!st)
    return st.error();
  r.bytes = w_.stats().file_bytes;
  return r;
}

Report Recorder::report(const std::string &ended) {
  Report r;
  r.ended = ended;
  r.channels.push_back({kRegistryTopic, registry_messages_, 0});
  r.messages += registry_messages_;
  if (log_channel_) {
    r.channels.push_back({msg::kLogTopic, log_messages_, log_ ? log_->lost() : 0});
    r.messages += log_messages_;
  }
  if (scene_channel_) {
    r.channels.push_back({msg::kSceneTopic, scene_messages_, 0});
    r.channels.push_back({msg::kTransformTopic, tf_messages_, 0});
    r.messages += scene_messages_ + tf_messages_;
  }
  for (auto &v : vars_) {
    r.channels.push_back({v.name, v.messages, v.dropped});
    r.messages += v.messages + v.pose_messages;
    if (v.pose_channel)
      r.channels.push_back({v.name + "/pose", v.pose_messages, 0});
    r.dropped += v.dropped;
  }
  return r;
}

} // namespace

Result<Report> record(const Options &o, const std::atomic<bool> &stop,
                      const std::function<void()> &started) {
  auto bb = Blackboard::attach(o.blackboard, "fb-record");
  if (!bb)
    return bb.error();
  mcap::WriterOptions wo;
  wo.compression = o.compression;
  auto w = mcap::Writer::create(o.out, wo);
  if (!w)
    return w.error();
  Recorder rec(o, std::move(*bb), std::move(*w));
  return rec.run(stop, started);
}

} // namespace fb::record
