// The hub's threads: the main loop finds variables (every 200 ms) and rebuilds the components'
// view (every 500 ms); a WaitSet thread per 128 variables takes each write as it comes; the camera
// thread encodes at most image_hz frames a second, and only while someone looks.
#include "hub.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <ctime>

#include <nlohmann/json.hpp>
#include <set>
#include <utility>

#include "components.hpp"
#include "fb/codec/json.hpp"
#include "fb/record/messages.hpp"

namespace fb::web {

using namespace std::chrono_literals;
namespace msg = fb::record::msg;

namespace {
constexpr auto kScanEvery = 200ms;
constexpr std::int64_t kComponentsEveryNs = 500'000'000;
constexpr std::int64_t kRateWindowNs = 1'000'000'000;

} // namespace

double wall_ms() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) / 1e6;
}

// A Follower worker: each write of the variables it follows into the table, then one notice.
class Hub::Reader : public Follower::Worker {
public:
  explicit Reader(Hub &h) : hub_(h) {}
  bool changed(Handle h) override {
    any_ = true;
    return hub_.take(h);
  }
  Deadline woke(const std::vector<Handle> &) override {
    if (any_)
      hub_.notify();
    any_ = false;
    return after(kScanEvery);
  }

private:
  Hub &hub_;
  bool any_ = false;
};

Hub::Hub(Blackboard bb, HubConfig c)
    : bb_(std::move(bb)), cfg_(std::move(c)),
      follower_(
          bb_, {.added = [this](const VarInfo &v, Handle h) { return add(v, h); },
                .make_worker = [this](Follower::Lane) { return std::make_unique<Reader>(*this); }}),
      log_(bb_) {
  epoch_off_ = std::uint64_t(std::max<std::int64_t>(wall_clock_ns(), 0)) - bb_.now_ns();
}

Hub::~Hub() {
  stop();
}

void Hub::start(std::function<void()> changed) {
  changed_ = std::move(changed);
  scan();
  main_ = std::thread([this] {
    // The period of looking for new variables, cut short by fbd's death.
    while (!stop_ && bb_.wait_gone(after(kScanEvery)))
      scan();
    notify(); // the server sees the blackboard gone
  });
  camera_ = std::thread([this] { camera_loop(); });
}

void Hub::stop() {
  stop_ = true;
  for (std::thread *t : {&main_, &camera_})
    if (t->joinable())
      t->join();
  follower_.stop();
}

void Hub::notify() {
  if (changed_)
    changed_();
}

std::uint64_t Hub::changed_since(std::uint64_t since,
                                 const std::function<void(const Var &)> &f) const {
  std::lock_guard lk(mu_);
  for (auto &[name, v] : vars_)
    if (v.version > since)
      f(v);
  return version_;
}

void Hub::with_var(const std::string &name, const std::function<void(const Var &)> &f) const {
  std::lock_guard lk(mu_);
  if (auto it = vars_.find(name); it != vars_.end() && !it->second.gone)
    f(it->second);
}

std::shared_ptr<const Frame> Hub::frame() const {
  std::lock_guard lk(mu_);
  return frame_;
}

std::pair<std::string, std::uint64_t> Hub::components() const {
  std::lock_guard lk(mu_);
  return {comps_, comps_version_};
}

// On the scanning thread (under scan_mu_): a variable new to the table, or declared again.
Follower::Lane Hub::add(const VarInfo &info, Handle h) {
  std::lock_guard lk(mu_);
  Var &v = vars_[info.name];
  v = Var{};
  v.h = h, v.name = info.name, v.type = info.type, v.version = ++version_;
  by_handle_[{h.index, h.gen}] = info.name;
  added_ = true;
  if (info.type != Type::blob)
    return Follower::Lane::shared;
  if (info.name == cfg_.camera)
    camera_h_ = h, have_camera_ = true; // the camera loop reads it at its own rate
  return Follower::Lane::none;          // a blob's summary comes from the listing
}

void Hub::scan() {
  std::lock_guard sl(scan_mu_);
  auto list = follower_.scan();
  bool any = false;
  {
    std::lock_guard lk(mu_);
    any = std::exchange(added_, false);
    std::set<std::string> seen;
    for (auto &info : list) {
      seen.insert(info.name);
      auto it = vars_.find(info.name);
      if (it == vars_.end())
        continue; // declared since the follower's listing: the next scan adds it
      Var &v = it->second;
      if (v.link_src != info.link_src)
        v.link_src = info.link_src, v.version = ++version_, any = true;
      if (info.type == Type::blob && info.seq != v.seq) {
        take_blob_summary(v, info);
        any = true;
      }
    }
    for (auto &[name, v] : vars_)
      if (!v.gone && !seen.count(name)) {
        v.gone = true, v.version = ++version_, any = true;
        if (name == cfg_.camera)
          have_camera_ = false;
      }
  }
  if (mono_ns() >= next_components_ns_) {
    next_components_ns_ = mono_ns() + kComponentsEveryNs;
    update_components();
    any = true;
  }
  any |= take_log();
  if (any)
    notify();
}

bool Hub::take_log() {
  auto lines = log_.poll();
  if (lines.empty())
    return false;
  std::lock_guard lk(mu_);
  for (auto &l : lines) {
    LogEntry e;
    e.index = ++log_index_;
    e.wall_ns = std::uint64_t(std::max<std::int64_t>(l.wall_ns, 0));
    e.page = codec::dump({{"i", e.index},
                          {"t", double(l.wall_ns) / 1e6},
                          {"lv", int(l.level)},
                          {"n", l.name},
                          {"x", l.text}});
    e.foxglove = record::msg::log_json(l);
    log_lines_.push_back(std::move(e));
    if (log_lines_.size() > kLogKept)
      log_lines_.pop_front();
  }
  return true;
}

std::uint64_t Hub::log_since(std::uint64_t after,
                             const std::function<void(const LogEntry &)> &f) const {
  std::lock_guard lk(mu_);
  for (auto &e : log_lines_)
    if (e.index > after)
      f(e);
  return log_index_;
}

void Hub::update_components() {
  std::string js;
  try { // a component's contract is another process's JSON: nothing in it may end fb-web
    js = components_json(bb_);
  } catch (const std::exception &e) {
    std::fprintf(stderr, "fb-web: the components' view failed: %s\n", e.what());
    return;
  }
  std::lock_guard lk(mu_);
  if (js != comps_)
    comps_ = std::move(js), ++comps_version_;
}

void Hub::take_blob_summary(Var &v, const VarInfo &info) {
  v.seq = info.seq, v.stamp_ns = info.stamp_ns, v.writer = info.writer, v.read_wall_ms = wall_ms();
  v.version = ++version_;
  auto view = bb_.view(v.h);
  if (!view) {
    v.summary = "blob";
    return;
  }
  const BlobHeader &bh = view->header();
  char b[96];
  if (bh.format != PixelFormat::none)
    std::snprintf(b, sizeof b, "image %ux%u %s, frame %llu", bh.width, bh.height,
                  pixel_format_name(bh.format), (unsigned long long)bh.frame);
  else
    std::snprintf(b, sizeof b, "blob %zu B", view->data().size());
  v.summary = b;
  // A small blob that is no image (a contract) as a recording has it, for Foxglove.
  v.blob_json = bh.format == PixelFormat::none && view->data().size() <= kBlobJsonMax
                    ? msg::blob_json(*view, info.writer, false, 0)
                    : std::string();
}

namespace {

void keep_history(Var &v, const Sample &s, double now_ms) {
  if (!s.seq)
    return;
  auto *vec = std::get_if<std::vector<double>>(&s.value);
  bool number = s.type == Type::boolean || s.type == Type::int64 || s.type == Type::float64;
  if (!number && !(vec && vec->size() <= kHistoryMaxVector))
    return;
  if (!v.history.empty() && now_ms - v.history.back().first < 1000.0 / kHistoryHz)
    return;
  v.history.emplace_back(now_ms, s.value);
  while (!v.history.empty() && now_ms - v.history.front().first > kHistoryMs)
    v.history.pop_front();
}

} // namespace

std::string Hub::history_json(const std::vector<std::string> &names) const {
  nlohmann::json vars = nlohmann::json::object();
  std::lock_guard lk(mu_);
  for (std::size_t i = 0; i < names.size() && i < 32; ++i) {
    auto it = vars_.find(names[i]);
    if (it == vars_.end() || it->second.history.empty())
      continue;
    nlohmann::json pts = nlohmann::json::array();
    for (auto &[t, value] : it->second.history)
      pts.push_back({t, codec::to_json(value)});
    vars[names[i]] = std::move(pts);
  }
  return codec::dump({{"type", "history"}, {"span_ms", kHistoryMs}, {"vars", vars}});
}

// One variable's latest value into the table (a write that came and went in between is simply
// not shown: the page shows the latest, the rate counts seqs).
bool Hub::take(Handle h) {
  auto s = bb_.read(h);
  if (!s)
    return s.code() != Errc::removed; // removed: the next scan marks it gone
  std::string js = s->seq ? msg::sample_json(*s) : std::string();
  std::string pose =
      s->seq && s->type == Type::vector && (s->name == "sim/robot" || s->name == "sim/ball")
          ? msg::pose_json(*s, s->name == "sim/robot")
          : std::string();
  double now_ms = wall_ms();
  std::int64_t now = mono_ns();
  std::lock_guard lk(mu_);
  auto n = by_handle_.find({h.index, h.gen});
  if (n == by_handle_.end())
    return true;
  Var &v = vars_[n->second];
  if (v.gone || !(v.h == h) || (s->seq == v.seq && !v.json.empty()))
    return true;
  if (v.win_start_ns == 0)
    v.win_start_ns = now, v.win_seq = s->seq;
  if (now - v.win_start_ns >= kRateWindowNs) {
    v.rate_hz = double(s->seq - v.win_seq) / (double(now - v.win_start_ns) / 1e9);
    v.win_start_ns = now, v.win_seq = s->seq;
  }
  keep_history(v, *s, now_ms);
  v.json = std::move(js);
  if (!pose.empty())
    v.where = std::get<std::vector<double>>(s->value);
  v.pose = std::move(pose);
  v.seq = s->seq, v.stamp_ns = s->stamp_ns, v.writer = s->writer, v.read_wall_ms = now_ms;
  v.version = ++version_;
  return true;
}

void Hub::camera_loop() {
  // Encoding is the heaviest thing fb-web does: below the components in priority.
  (void)setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 10);
  const auto min_gap = std::chrono::nanoseconds(std::int64_t(1e9 / cfg_.image_hz));
  auto next = std::chrono::steady_clock::now();
  std::uint64_t last_seq = 0;
  while (!stop_ && bb_.alive()) {
    if (!have_camera_ || (want_frames == 0 && want_foxglove_frames == 0)) {
      std::this_thread::sleep_for(50ms); // nobody looks: nothing to encode
      continue;
    }
    Handle h;
    std::string writer; // as the table has it (the scan keeps it)
    {
      std::lock_guard lk(mu_);
      h = camera_h_;
      if (auto it = vars_.find(cfg_.camera); it != vars_.end())
        writer = it->second.writer;
    }
    auto seq = bb_.wait_for_change(cfg_.camera, last_seq, after(kScanEvery));
    if (!seq || *seq == last_seq)
      continue;
    std::this_thread::sleep_until(next); // the rate cap: then the newest frame
    next = std::chrono::steady_clock::now() + min_gap;
    auto view = bb_.view(h);
    if (!view)
      continue;
    last_seq = view->seq();
    auto f = std::make_shared<Frame>();
    if (!msg::encode_jpeg(*view, cfg_.quality, f->jpeg))
      continue;
    const BlobHeader &bh = view->header();
    auto active = bb_.get("Camera/active");
    auto *cam = active ? std::get_if<std::string>(&active->value) : nullptr;
    char b[320];
    std::snprintf(b, sizeof b,
                  "{\"name\":\"%s\",\"seq\":%llu,\"frame\":%llu,\"width\":%u,\"height\":%u,"
                  "\"format\":\"%s\",\"camera\":\"%s\",\"capture_ns\":%llu}",
                  cfg_.camera.c_str(), (unsigned long long)view->seq(),
                  (unsigned long long)bh.frame, bh.width, bh.height, pixel_format_name(bh.format),
                  cam && (*cam == "top" || *cam == "bottom") ? cam->c_str() : "",
                  (unsigned long long)bh.capture_ns);
    f->meta = b;
    f->capture_ns = bh.capture_ns;
    if (want_foxglove_frames > 0)
      f->foxglove = msg::jpeg_json(*view, writer, f->jpeg);
    {
      std::lock_guard lk(mu_);
      f->version = ++version_;
      frame_ = std::move(f);
    }
    notify();
  }
}

} // namespace fb::web
