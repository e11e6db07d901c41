// fb-bridge: a local blackboard on Cyclone DDS (followball.idl is the interface).
//   fb-bridge -b NAME [--domain D] [--loopback] [--publish GLOB[@HZ]]... [--subscribe GLOB]...
//             [--mirror GLOB[@HZ]]... [--allow-write GLOB]... [--image jpeg|raw] [--jpeg-quality Q]
//             [--image-hz HZ]
// --publish sends the changes of matching variables (at most HZ per variable); --subscribe takes
// in matching variables other bridges publish; --mirror is both. Nothing from the network writes
// here unless it matches --allow-write: a variable's name, or VERB:TARGET for commands
// (activate:Head, modulate:*, connect:Head/pan, set is the variable's name). Rejections are
// answered (commands), counted (Bridge/rejected) and logged.
// Echo: what this bridge writes locally is never published again (its writer is the bridge),
// and samples carry their origin, so two mirroring bridges do not loop.
#include <CLI/CLI.hpp>

#include "fb/usage.hpp"

#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <deque>
#include <map>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <set>
#include <signal.h>
#include <thread>
#include <tuple>
#include <unistd.h>

#include "blob_in.hpp"
#include "dds_link.hpp"
#include "fb/activation.hpp"
#include "fb/blackboard.hpp"
#include "fb/waitset.hpp"

using namespace fb;
using namespace std::chrono_literals;

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop = true;
}

std::int64_t mono_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct Pattern {
  std::string glob;
  double max_hz = 0; // 0: every change
};

bool parse_pattern(const std::string &opt, const std::string &s, Pattern &p, std::string &err) {
  auto at = s.rfind('@');
  p.glob = s.substr(0, at);
  if (p.glob.empty()) {
    err = "bad " + opt + " '" + s + "': expected GLOB or GLOB@HZ";
    return false;
  }
  if (at != std::string::npos) {
    char *end = nullptr;
    p.max_hz = std::strtod(s.c_str() + at + 1, &end);
    if (!end || *end || !(p.max_hz > 0)) {
      err = "bad " + opt + " '" + s + "': the rate after @ must be a number of Hz > 0";
      return false;
    }
  }
  return true;
}

// A local variable this bridge publishes.
struct Out {
  Handle h;
  std::string name;
  Type type = Type::none;
  bool state = false; // on fb_variable_state (else stream)
  std::int64_t min_interval_ns = 0;
  std::uint64_t last_seq = 0;
  std::int64_t last_pub_ns = 0;
  std::int64_t resend_at_ns = 0; // a stream's last value goes out once more when it went quiet
  bool pending = false, gone = false;
};

// Best-effort can lose a stream's last sample, and a lost last sample is a stale value for good
// (a stop command that never arrives). So a stream variable that has been quiet this long is
// sent once more; receivers drop the duplicate by (origin, seq).
constexpr std::int64_t kQuietResendNs = 100'000'000;

// Strings, booleans, contracts, component states, parameters and frequencies are states
// (reliable, late joiners get them); numbers, vectors and other blobs (images) are streams.
bool is_state(const std::string &name, Type t) {
  if (t == Type::string || t == Type::boolean)
    return true;
  return dds::glob("*/state", name) || dds::glob("*/contract", name) ||
         dds::glob("*/param/*", name) || dds::glob("*/freq", name);
}

class Bridge {
public:
  struct Config {
    std::string bb_name;
    dds::Options dds;
    std::vector<Pattern> publish, subscribe;
    std::vector<std::string> allow;
    bool jpeg = true;
    int quality = 80;
    double image_hz = 15;
  };

  Bridge(Config c, Blackboard bb, dds::Link link)
      : cfg_(std::move(c)), bb_(std::move(bb)), link_(link), origin_(dds::origin_id(cfg_.bb_name)) {
    dds_qos_t *qs = dds::qos_state(), *qx = dds::qos_stream(), *qb = dds::qos_bridge(),
              *qc = dds::qos_command();
    w_state_ = dds_create_writer(link_.participant, link_.state, qs, nullptr);
    w_stream_ = dds_create_writer(link_.participant, link_.stream, qx, nullptr);
    w_comp_ = dds_create_writer(link_.participant, link_.component, qs, nullptr);
    w_bridge_ = dds_create_writer(link_.participant, link_.bridge, qb, nullptr);
    w_reply_ = dds_create_writer(link_.participant, link_.reply, qc, nullptr);
    r_cmd_ = dds_create_reader(link_.participant, link_.command, qc, nullptr);
    // Forget a peer's stale instances 30 s after its writers went.
    dds_qos_t *qbr = dds::qos_bridge();
    dds_qset_reader_data_lifecycle(qbr, DDS_SECS(30), DDS_SECS(30));
    r_bridge_ = dds_create_reader(link_.participant, link_.bridge, qbr, nullptr);
    dds_delete_qos(qbr);
    if (!cfg_.subscribe.empty()) {
      // Variables are taken in on Cyclone's receive thread (a listener), not handed to a waitset
      // thread: one thread wake less per hop. Taking in never blocks (a blackboard write), so the
      // receive thread is not held up; commands, which may wait, go to the inbound thread.
      dds_listener_t *l = dds_create_listener(this);
      dds_lset_data_available(l, [](dds_entity_t r, void *arg) {
        auto *self = static_cast<Bridge *>(arg);
        // Nothing from the network may end the process: no exception leaves Cyclone's thread.
        self->drain(r, [self](void *p) {
          const auto &v = *static_cast<fb_dds_Variable *>(p);
          try {
            self->variable(v);
          } catch (const std::exception &e) {
            self->reject("'" + dds::get(v.name) + "'", std::string("threw: ") + e.what());
          } catch (...) {
            self->reject("'" + dds::get(v.name) + "'", "threw");
          }
        });
      });
      r_state_ = dds_create_reader(link_.participant, link_.state, qs, l);
      r_stream_ = dds_create_reader(link_.participant, link_.stream, qx, l);
      dds_delete_listener(l);
    }
    for (auto *q : {qs, qx, qb, qc})
      dds_delete_qos(q);
    auto decl = [&](const char *n, Type t) { return bb_.declare(n, t).value(); };
    h_published_ = decl("Bridge/published", Type::int64);
    h_received_ = decl("Bridge/received", Type::int64);
    h_rejected_ = decl("Bridge/rejected", Type::int64);
    h_peers_ = decl("Bridge/peers", Type::string);
    h_peers_alive_ = decl("Bridge/peers_alive", Type::int64);
    (void)bb_.write(h_published_, std::int64_t(0));
    (void)bb_.write(h_received_, std::int64_t(0));
    (void)bb_.write(h_rejected_, std::int64_t(0));
    (void)bb_.write(h_peers_, "");
    (void)bb_.write(h_peers_alive_, std::int64_t(0));
    dds::on_undeserialisable(
        [](void *self, std::string_view line) {
          auto *b = static_cast<Bridge *>(self);
          std::lock_guard lk(b->bad_mu_);
          ++b->bad_;
          auto at = line.find("deserialization"); // the GUID before it says little to people
          b->bad_last_.assign(line.substr(at == line.npos ? 0 : at, 200));
        },
        this);
  }
  ~Bridge() { dds::on_undeserialisable(nullptr, nullptr); }

  bool ok() const {
    for (auto e : {w_state_, w_stream_, w_comp_, w_bridge_, w_reply_, r_cmd_, r_bridge_})
      if (e < 0)
        return false;
    return r_state_ >= 0 && r_stream_ >= 0;
  }

  int run() {
    std::thread in([this] { inbound(); });
    std::int64_t next_info = 0;
    while (!g_stop && !dead_) {
      scan();
      publish_components();
      watch_peers();
      count_undeserialisable();
      if (mono_ns() >= next_info || counters_changed()) {
        publish_info();
        next_info = mono_ns() + 1'000'000'000;
      }
      if (auto st = bb_.alive(); !st) { // the library's watcher saw fbd die or shut down
        std::fprintf(stderr, "fb-bridge: %s\n", st.message().c_str());
        dead_ = true;
      }
      std::this_thread::sleep_for(100ms); // the scan's period: new variables, components, peers
    }
    g_stop = true;
    for (auto &w : workers_)
      w->t.join();
    in.join();
    (void)dds_unregister_instance(w_bridge_, &info_);
    return dead_ ? 4 : 0;
  }

private:
  // --- local -> DDS ---------------------------------------------------------------------------
  struct Worker {
    std::thread t;
    std::mutex m;
    std::vector<std::size_t> incoming; // indices into outs_ to attach
    std::size_t count = 0;
  };

  const Pattern *publish_match(const std::string &name) const {
    for (auto &p : cfg_.publish)
      if (dds::glob(p.glob, name))
        return &p;
    return nullptr;
  }

  // New matching variables get a worker (a WaitSet of up to 128) and their current value sent.
  void scan() {
    if (cfg_.publish.empty())
      return;
    for (auto &v : bb_.list("*")) {
      if (v.name.rfind("Bridge/", 0) == 0)
        continue;
      std::lock_guard lk(mu_);
      if (by_name_.count(v.name) && !outs_[by_name_[v.name]].gone)
        continue;
      const Pattern *p = publish_match(v.name);
      if (!p)
        continue;
      auto h = bb_.find(v.name);
      if (!h)
        continue;
      Out o;
      o.h = *h;
      o.name = v.name;
      o.type = v.type;
      o.state = is_state(v.name, v.type);
      double hz =
          p->max_hz > 0 ? p->max_hz : (v.type == Type::blob && !o.state ? cfg_.image_hz : 0);
      o.min_interval_ns = hz > 0 ? std::int64_t(1e9 / hz) : 0;
      std::size_t idx = outs_.size();
      if (by_name_.count(v.name))
        idx = by_name_[v.name], outs_[idx] = o;
      else
        outs_.push_back(o), by_name_[v.name] = idx;
      publish_locked(outs_[idx], true);
      Worker *w = nullptr;
      for (auto &x : workers_)
        if (x->count < WaitSet::kCapacity)
          w = x.get();
      if (!w) {
        workers_.push_back(std::make_unique<Worker>());
        w = workers_.back().get();
        w->t = std::thread([this, w] { work(*w); });
      }
      std::lock_guard wl(w->m);
      w->incoming.push_back(idx);
      ++w->count;
    }
  }

  void work(Worker &w) {
    WaitSet ws(bb_);
    std::map<std::uint32_t, std::size_t> idx_of; // handle index -> outs_ index
    std::vector<std::size_t> mine;
    while (!g_stop) {
      std::vector<std::size_t> fresh;
      {
        std::lock_guard wl(
            w.m); // never held with mu_ taken after it: scan() nests them the other way
        fresh.swap(w.incoming);
      }
      if (!fresh.empty()) {
        std::lock_guard lk(mu_);
        for (auto i : fresh) {
          (void)ws.attach(outs_[i].h);
          idx_of[outs_[i].h.index] = i;
          mine.push_back(i);
        }
      }
      // Wake for writes, or when a rate-limited change falls due.
      std::int64_t due = mono_ns() + 100'000'000;
      {
        std::lock_guard lk(mu_);
        for (auto i : mine) {
          if (outs_[i].pending)
            due = std::min(due, outs_[i].last_pub_ns + outs_[i].min_interval_ns);
          if (outs_[i].resend_at_ns)
            due = std::min(due, outs_[i].resend_at_ns);
        }
      }
      auto got = ws.wait(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(due)));
      if (!got) {
        dead_ = true; // the blackboard shut down
        return;
      }
      std::lock_guard lk(mu_);
      for (Handle h : *got) {
        Out &o = outs_[idx_of[h.index]];
        publish_locked(o, false);
        if (o.gone)
          ws.detach(h);
      }
      const std::int64_t now = mono_ns();
      for (auto i : mine) {
        Out &o = outs_[i];
        if (o.gone)
          continue;
        if (o.pending)
          publish_locked(o, false);
        else if (o.resend_at_ns && now >= o.resend_at_ns) {
          publish_locked(o, true);
          o.resend_at_ns = 0;
        }
      }
    }
  }

  void fill_key(fb_dds_Variable &s, const std::string &name) {
    dds::put(s.blackboard, cfg_.bb_name);
    dds::put(s.name, name);
    dds::put(s.origin, origin_);
  }

  // With mu_ held. force: send the current value even if already sent and regardless of the rate.
  void publish_locked(Out &o, bool force) {
    if (o.gone)
      return;
    fb_dds_Variable s;
    std::memset(&s, 0, sizeof s);
    fill_key(s, o.name);
    std::optional<BlobView> view;
    std::vector<uchar> jpeg;
    if (o.type == Type::blob) {
      auto v = bb_.view(o.h);
      if (!v) {
        if (v.code() == Errc::removed)
          return retire(o);
        return; // never published yet
      }
      if (v->seq() == o.last_seq && !force)
        return;
      auto meta = bb_.read(o.h);                  // who published it
      if (meta && meta->writer_pid == getpid()) { // an image we took in: never sent back
        o.last_seq = v->seq();
        return;
      }
      if (!rate_ok(o, force))
        return;
      o.last_seq = v->seq();
      view.emplace(std::move(*v));
      s.seq = view->seq();
      s.stamp_ns = view->stamp_ns();
      if (meta)
        dds::put(s.writer, meta->writer), s.writer_pid = meta->writer_pid;
      if (!encode_blob(*view, s.value, jpeg))
        return;
    } else {
      auto v = bb_.read(o.h);
      if (!v) {
        if (v.code() == Errc::removed)
          return retire(o);
        return;
      }
      if (v->seq == 0 || (v->seq == o.last_seq && !force))
        return;
      if (v->writer_pid == getpid()) { // our own write of a remote value: never sent back (echo)
        o.last_seq = v->seq;
        return;
      }
      if (!rate_ok(o, force))
        return;
      o.last_seq = v->seq;
      s.seq = v->seq;
      s.stamp_ns = v->stamp_ns;
      dds::put(s.writer, v->writer);
      s.writer_pid = v->writer_pid;
      if (!dds::to_dds(v->value, s.value))
        return;
      // to_dds points the sample at v's vector: write before v goes.
      write_sample(o, s);
      return;
    }
    write_sample(o, s);
  }

  bool rate_ok(Out &o, bool force) {
    std::int64_t now = mono_ns();
    if (!force && o.min_interval_ns && now - o.last_pub_ns < o.min_interval_ns) {
      o.pending = true;
      return false;
    }
    o.pending = false;
    o.last_pub_ns = now;
    return true;
  }

  void write_sample(Out &o, fb_dds_Variable &s) {
    if (dds_write(o.state ? w_state_ : w_stream_, &s) == DDS_RETCODE_OK)
      ++published_;
    if (!o.state && o.type != Type::blob)
      o.resend_at_ns = mono_ns() + kQuietResendNs;
  }

  void retire(Out &o) {
    o.gone = true;
    fb_dds_Variable key;
    std::memset(&key, 0, sizeof key);
    fill_key(key, o.name);
    (void)dds_dispose(o.state ? w_state_ : w_stream_, &key);
  }

  bool encode_blob(const BlobView &v, fb_dds_VarValue &out, std::vector<uchar> &jpeg) {
    const BlobHeader &h = v.header();
    out._d = fb_dds_KIND_BLOB;
    fb_dds_BlobData &b = out._u.blob;
    b.width = h.width, b.height = h.height, b.stride = h.stride, b.format = std::uint32_t(h.format);
    b.capture_ns = h.capture_ns, b.frame = h.frame;
    auto bytes = v.data();
    if (bytes.size() > 4u << 20)
      return false; // the IDL's bound
    bool image = h.format != PixelFormat::none;
    // A header that lies about its bytes is never encoded (that would read past the chunk) nor
    // sent on for others to trust.
    if (image) {
      if (auto st = validate_image(h, bytes.size()); !st) {
        reject("local image (not published)", st.message());
        return false;
      }
    }
    if (image && cfg_.jpeg) {
      auto *px = const_cast<std::byte *>(bytes.data());
      cv::Mat m;
      if (h.format == PixelFormat::gray8)
        m = cv::Mat(int(h.height), int(h.width), CV_8UC1, px, h.stride);
      else if (h.format == PixelFormat::yuv422) {
        cv::cvtColor(cv::Mat(int(h.height), int(h.width), CV_8UC2, px, h.stride), m,
                     cv::COLOR_YUV2BGR_YUYV);
        b.format = std::uint32_t(PixelFormat::bgr8); // JPEG carries 3 channels
        b.stride = h.width * 3;
      } else
        m = cv::Mat(int(h.height), int(h.width), CV_8UC3, px, h.stride);
      try {
        if (!cv::imencode(".jpg", m, jpeg, {cv::IMWRITE_JPEG_QUALITY, cfg_.quality}))
          return false;
      } catch (const cv::Exception &e) {
        reject("local image (not published)", e.what());
        return false;
      }
      dds::put(b.encoding, "jpeg");
      b.data._buffer = jpeg.data();
      b.data._length = b.data._maximum = std::uint32_t(jpeg.size());
    } else {
      dds::put(b.encoding, "raw");
      // Straight from the chunk: the only copy is DDS's serialisation.
      b.data._buffer = reinterpret_cast<std::uint8_t *>(const_cast<std::byte *>(bytes.data()));
      b.data._length = b.data._maximum = std::uint32_t(bytes.size());
    }
    b.data._release = false;
    return true;
  }

  // --- DDS -> local ---------------------------------------------------------------------------
  void inbound() {
    dds_entity_t ws = dds_create_waitset(link_.participant);
    std::vector<dds_entity_t> conds;
    for (dds_entity_t r : {r_cmd_}) {
      if (!r)
        continue;
      dds_entity_t c = dds_create_readcondition(r, DDS_ANY_STATE);
      dds_waitset_attach(ws, c, r);
      conds.push_back(c);
    }
    while (!g_stop) {
      dds_waitset_wait(ws, nullptr, 0, DDS_MSECS(100));
      drain(r_cmd_, [this](void *p) { command(*static_cast<fb_dds_Command *>(p)); });
    }
    dds_delete(ws);
  }

  template <class F> void drain(dds_entity_t r, F &&f) {
    for (;;) {
      void *samples[16] = {};
      dds_sample_info_t info[16];
      int n = dds_take(r, samples, info, 16, 16);
      if (n <= 0)
        return;
      for (int i = 0; i < n; ++i)
        if (info[i].valid_data)
          f(samples[i]);
      dds_return_loan(r, samples, n);
    }
  }

  bool allowed(const std::string &what) const {
    for (auto &g : cfg_.allow)
      if (dds::glob(g, what))
        return true;
    return false;
  }

  void reject(const std::string &what, const std::string &why) {
    ++rejected_;
    (void)bb_.write(h_rejected_, std::int64_t(rejected_));
    // One line per name and reason: a flood of rejections does not flood the log.
    std::lock_guard lk(log_mu_);
    if (logged_.size() < 1000 && logged_.insert(what + why).second)
      std::fprintf(stderr, "fb-bridge[%s]: rejected %s: %s\n", cfg_.bb_name.c_str(), what.c_str(),
                   why.c_str());
  }

  void variable(const fb_dds_Variable &s) {
    std::string name = dds::get(s.name), from = dds::get(s.blackboard);
    if (dds::get(s.origin) == origin_ || from == cfg_.bb_name)
      return; // ours, or our blackboard's
    bool wanted = false;
    for (auto &p : cfg_.subscribe)
      wanted |= dds::glob(p.glob, name);
    if (!wanted)
      return;
    std::string origin = dds::get(s.origin);
    {
      // The quiet resend, or a peer's resend on (re)joining: applied once.
      std::lock_guard lk(applied_mu_); // listeners may run on more than one receive thread
      auto &last = applied_[name];
      if (last.first == origin && last.second == s.seq)
        return;
      last = {origin, s.seq};
    }
    std::string what = "'" + name + "' from " + from;
    if (auto st = validate_name(name); !st)
      return reject(what, st.message());
    if (name.rfind("Bridge/", 0) == 0 || name.rfind("sys/", 0) == 0)
      return reject(what, "Bridge/ and sys/ belong to each blackboard's own bridge and fbd");
    if (!allowed(name))
      return reject(what, "not in --allow-write");
    Type t = dds::type_of(s.value);
    if (t == Type::none)
      return reject(what, "no value");
    if (s.seq >= (1ull << 56))
      return reject(what,
                    "seq " + std::to_string(s.seq) + " is beyond the 56 bits a blackboard keeps");
    auto h = bb_.declare(name, t);
    if (!h)
      return reject(what, h.message());
    Status st;
    if (t == Type::blob) {
      st = write_blob(*h, s.value._u.blob);
    } else {
      Value v;
      if (!dds::from_dds(s.value, v))
        return reject(what, "malformed value");
      st = bb_.write_replica(*h, v, s.seq, s.stamp_ns);
    }
    if (!st)
      return reject(what, st.message());
    ++received_;
    (void)bb_.write(h_received_, std::int64_t(received_));
  }

  Status write_blob(Handle h, const fb_dds_BlobData &b) {
    dds::SampleBlob in{b.width,        b.height,       b.stride,     b.format, dds::get(b.encoding),
                       b.data._buffer, b.data._length, b.capture_ns, b.frame};
    return dds::take_in_blob(bb_, h, in);
  }

  void command(const fb_dds_Command &c) {
    if (dds::get(c.blackboard) != cfg_.bb_name)
      return;
    std::string from = dds::get(c.from);
    // A retried command (its reply was lost, or the requester sent before it matched us):
    // answer again, do not act twice.
    for (auto &r : recent_)
      if (r.first == from && r.second->id == c.id) {
        (void)dds_write(w_reply_, r.second.get());
        return;
      }
    auto rep = std::make_shared<fb_dds_Reply>();
    std::memset(rep.get(), 0, sizeof *rep);
    dds::put(rep->from, from);
    rep->id = c.id;
    dds::put(rep->blackboard, cfg_.bb_name);
    std::vector<fb_dds_Variable> vars;
    std::vector<std::vector<double>> keep; // vectors the snapshot's samples point into
    Status st = execute(c, vars, keep);
    rep->code = exit_status(st.code());
    dds::put(rep->message, st ? "ok" : st.message());
    rep->variables._buffer = vars.data();
    rep->variables._length = rep->variables._maximum = std::uint32_t(vars.size());
    rep->variables._release = false;
    (void)dds_write(w_reply_, rep.get());
    rep->variables = {}; // the retry cache keeps no pointers into vars
    recent_.emplace_back(from, rep);
    if (recent_.size() > 64)
      recent_.pop_front();
  }

  Status execute(const fb_dds_Command &c, std::vector<fb_dds_Variable> &vars,
                 std::vector<std::vector<double>> &keep) {
    std::string name = dds::get(c.name), name2 = dds::get(c.name2);
    static const char *verbs[] = {"set",     "activate",   "deactivate", "modulate",
                                  "connect", "disconnect", "snapshot"};
    if (unsigned(c.verb) > 6)
      return {Errc::invalid_argument, "unknown command verb " + std::to_string(int(c.verb))};
    std::string verb = verbs[c.verb];
    if (c.verb == fb_dds_VERB_SNAPSHOT) {
      // Reading is open, but only what this bridge publishes is visible.
      auto list = bb_.list(name.empty() ? "*" : name);
      keep.reserve(list.size());
      for (auto &v : list) {
        if (!publish_match(v.name) || vars.size() >= 1024)
          continue;
        fb_dds_Variable s;
        std::memset(&s, 0, sizeof s);
        fill_key(s, v.name);
        s.seq = v.seq;
        s.stamp_ns = v.stamp_ns;
        dds::put(s.writer, v.writer);
        s.writer_pid = v.writer_pid;
        if (v.type == Type::blob) {
          s.value._d = fb_dds_KIND_BLOB; // metadata only: fetch images from the stream
          auto bh = bb_.find(v.name);
          if (auto view = bh ? bb_.view(*bh) : Result<BlobView>(Errc::not_found, "")) {
            auto &h = view->header();
            s.value._u.blob.width = h.width, s.value._u.blob.height = h.height;
            s.value._u.blob.format = std::uint32_t(h.format), s.value._u.blob.frame = h.frame;
          }
          dds::put(s.value._u.blob.encoding, "none");
        } else if (v.seq) {
          auto smp = bb_.get(v.name);
          if (!smp)
            continue;
          if (auto *vec = std::get_if<std::vector<double>>(&smp->value)) {
            keep.push_back(*vec); // reserved above: what the sample points at never moves
            smp->value = Value{};
            s.value._d = fb_dds_KIND_VECTOR;
            s.value._u.v = {std::uint32_t(keep.back().size()), std::uint32_t(keep.back().size()),
                            keep.back().data(), false};
          } else if (!dds::to_dds(smp->value, s.value)) {
            continue;
          }
        }
        vars.push_back(s);
      }
      return {};
    }
    // What a command writes: set a variable, a link's destination, a component.
    std::string target = c.verb == fb_dds_VERB_SET ? name
                         : (c.verb == fb_dds_VERB_CONNECT || c.verb == fb_dds_VERB_DISCONNECT)
                             ? verb + ":" + name2
                             : verb + ":" + name;
    if (!allowed(target)) {
      reject("command " + target + " from " + dds::get(c.from), "not in --allow-write");
      return {Errc::refused, "fb-bridge on '" + cfg_.bb_name + "' does not allow '" + target +
                                 "' (--allow-write)"};
    }
    switch (c.verb) {
    case fb_dds_VERB_SET: {
      if (name.rfind("Bridge/", 0) == 0 || name.rfind("sys/", 0) == 0)
        return {Errc::refused, "'" + name + "' belongs to the blackboard's own bridge or fbd"};
      Value v;
      if (!dds::from_dds(c.value, v))
        return {Errc::invalid_argument, "set " + name + ": no value"};
      if (auto h = bb_.find(name)) {
        auto ht = bb_.type(*h);
        Type have = ht ? *ht : Type::none;
        if (have != type_of(v))
          return {Errc::type_mismatch, "variable '" + name + "' is " + type_name(have) + ", not " +
                                           type_name(type_of(v))};
      }
      return bb_.set(name, v);
    }
    case fb_dds_VERB_ACTIVATE:
    case fb_dds_VERB_MODULATE: {
      auto comp = component(bb_, name);
      if (!comp)
        return comp.status();
      Settings s;
      for (std::uint32_t i = 0; i < c.params._length; ++i) {
        std::string k = dds::get(c.params._buffer[i].name);
        double x = c.params._buffer[i].value;
        if (k == "freq") {
          s.freq_hz = x;
          continue;
        }
        const ParamSpec *spec = nullptr;
        for (auto &p : comp->params)
          if (p.name == k)
            spec = &p;
        if (!spec)
          return {Errc::not_found, "component '" + name + "' has no parameter '" + k + "'"};
        if (spec->type == Type::boolean)
          s.params.emplace_back(k, Value{x != 0});
        else if (spec->type == Type::int64)
          s.params.emplace_back(k, Value{std::int64_t(std::llround(x))});
        else
          s.params.emplace_back(k, Value{x});
      }
      if (c.verb == fb_dds_VERB_ACTIVATE)
        return activate(bb_, name, "fbctl-remote", true, s);
      return modulate(bb_, name, s);
    }
    case fb_dds_VERB_DEACTIVATE: {
      auto comp = component(bb_, name);
      if (!comp)
        return comp.status();
      return deactivate(bb_, name, "fbctl-remote", true);
    }
    case fb_dds_VERB_CONNECT:
      return bb_.connect(name, name2, c.gain, c.offset);
    case fb_dds_VERB_DISCONNECT:
      return bb_.disconnect(name2);
    default:
      return {Errc::invalid_argument, "unknown command"};
    }
  }

  // Samples Cyclone dropped as undeserialisable count as rejected; one log line a second at most.
  void count_undeserialisable() {
    std::uint64_t n;
    std::string last;
    {
      std::lock_guard lk(bad_mu_);
      n = bad_, last = bad_last_;
    }
    if (n > bad_counted_) {
      rejected_ += n - bad_counted_;
      bad_counted_ = n;
      (void)bb_.write(h_rejected_, std::int64_t(rejected_));
    }
    if (n > bad_logged_ && mono_ns() >= next_bad_log_ns_) {
      while (!last.empty() && (last.back() == '\n' || last.back() == ' '))
        last.pop_back();
      std::fprintf(stderr,
                   "fb-bridge[%s]: rejected %llu sample(s) that did not deserialise (%llu in "
                   "all; last: %s)\n",
                   cfg_.bb_name.c_str(), (unsigned long long)(n - bad_logged_),
                   (unsigned long long)n, fb::printable(last).c_str());
      bad_logged_ = n;
      next_bad_log_ns_ = mono_ns() + 1'000'000'000;
    }
  }

  // --- registry, peers, this bridge -----------------------------------------------------------
  void publish_components() {
    if (cfg_.publish.empty())
      return;
    std::set<std::string> now;
    for (auto &c : components(bb_)) {
      now.insert(c.name);
      fb_dds_Component s;
      std::memset(&s, 0, sizeof s);
      dds::put(s.blackboard, cfg_.bb_name);
      dds::put(s.name, c.name);
      dds::put(s.origin, origin_);
      s.state = c.state == ComponentState::active         ? fb_dds_COMP_ACTIVE
                : c.state == ComponentState::deactivating ? fb_dds_COMP_DEACTIVATING
                : c.state == ComponentState::crashed      ? fb_dds_COMP_CRASHED
                : c.state == ComponentState::inactive     ? fb_dds_COMP_INACTIVE
                                                          : fb_dds_COMP_GONE;
      s.pid = c.pid;
      s.alive = c.alive;
      s.freq_hz = c.freq_hz;
      s.activations = c.activations;
      fb_dds_NameT acts[16];
      fb_dds_Holder hold[16];
      std::size_t na = std::min<std::size_t>(16, c.actuators.size()),
                  nh = std::min<std::size_t>(16, c.holders.size());
      for (std::size_t i = 0; i < na; ++i)
        dds::put(acts[i], c.actuators[i]);
      for (std::size_t i = 0; i < nh; ++i) {
        std::memset(&hold[i], 0, sizeof hold[i]);
        dds::put(hold[i].name, c.holders[i].name);
        hold[i].is_component = c.holders[i].component;
      }
      s.actuators = {std::uint32_t(na), std::uint32_t(na), acts, false};
      s.holders = {std::uint32_t(nh), std::uint32_t(nh), hold, false};
      if (auto h = bb_.find(c.name + "/contract"))
        if (auto v = bb_.view(*h))
          dds::put(s.contract, std::string_view(reinterpret_cast<const char *>(v->data().data()),
                                                v->data().size()));
      // Only changes go out: a fingerprint of what a reader would see.
      std::string fp = std::to_string(s.state) + "|" + std::to_string(s.pid) + "|" +
                       std::to_string(s.alive) + "|" + std::to_string(s.freq_hz) + "|" +
                       std::to_string(s.activations) + "|" + dds::get(s.contract);
      for (std::size_t i = 0; i < nh; ++i)
        fp += "|" + c.holders[i].name;
      for (std::size_t i = 0; i < na; ++i)
        fp += "|" + c.actuators[i];
      if (comp_fp_[c.name] == fp)
        continue;
      comp_fp_[c.name] = fp;
      (void)dds_write(w_comp_, &s);
    }
    for (auto it = comp_fp_.begin(); it != comp_fp_.end();) {
      if (now.count(it->first)) {
        ++it;
        continue;
      }
      fb_dds_Component key;
      std::memset(&key, 0, sizeof key);
      dds::put(key.blackboard, cfg_.bb_name);
      dds::put(key.name, it->first);
      (void)dds_dispose(w_comp_, &key);
      it = comp_fp_.erase(it);
    }
    components_ = std::uint32_t(comp_fp_.size());
  }

  bool counters_changed() {
    auto now = std::make_tuple(published_.load(), received_.load(), rejected_.load(), components_);
    if (now == last_counters_)
      return false;
    last_counters_ = now;
    return true;
  }

  void publish_info() {
    std::memset(&info_, 0, sizeof info_);
    dds::put(info_.origin, origin_);
    dds::put(info_.blackboard, cfg_.bb_name);
    char host[64] = "";
    gethostname(host, sizeof host - 1);
    dds::put(info_.host, host);
    info_.pid = getpid();
    info_.started_ns = started_ns_;
    info_.published = published_;
    info_.received = received_;
    info_.rejected = rejected_;
    info_.components = components_;
    std::size_t n = std::min<std::size_t>(16, cfg_.allow.size());
    for (std::size_t i = 0; i < n; ++i)
      dds::put(allow_[i], cfg_.allow[i]);
    info_.allow_write = {std::uint32_t(n), std::uint32_t(n), allow_, false};
    (void)dds_write(w_bridge_, &info_);
    (void)bb_.write(h_published_, std::int64_t(published_));
  }

  // Peers from fb_bridge's instance states: a killed bridge's writer loses its liveliness.
  void watch_peers() {
    void *samples[64] = {};
    dds_sample_info_t info[64];
    int n = dds_read(r_bridge_, samples, info, 64, 64);
    std::map<std::string, bool> alive; // blackboard -> any of its bridges alive
    bool newcomer = false;
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data)
        continue;
      auto *b = static_cast<fb_dds_Bridge *>(samples[i]);
      std::string origin = dds::get(b->origin);
      if (origin == origin_)
        continue;
      bool up = info[i].instance_state == DDS_IST_ALIVE;
      alive[dds::get(b->blackboard)] |= up;
      auto it = peer_origin_.find(origin);
      if (it == peer_origin_.end() || it->second != up) {
        if (up)
          newcomer = true;
        std::fprintf(stderr, "fb-bridge[%s]: peer %s (blackboard %s) %s\n", cfg_.bb_name.c_str(),
                     origin.c_str(), dds::get(b->blackboard).c_str(), up ? "joined" : "lost");
        peer_origin_[origin] = up;
      }
    }
    if (n > 0)
      dds_return_loan(r_bridge_, samples, n);
    std::string peers;
    std::int64_t up = 0;
    for (auto &[bbn, a] : alive) {
      peers += (peers.empty() ? "" : ",") + bbn + ":" + (a ? "alive" : "lost");
      up += a;
    }
    if (peers.size() > kMaxStringLen)
      peers = peers.substr(0, kMaxStringLen);
    if (peers != last_peers_) {
      (void)bb_.write(h_peers_, peers);
      (void)bb_.write(h_peers_alive_, up);
      last_peers_ = peers;
    }
    // A peer that (re)joined has missed the streams' last values: send them once.
    if (newcomer) {
      std::lock_guard lk(mu_);
      for (auto &o : outs_)
        if (!o.state)
          publish_locked(o, true);
    }
  }

  Config cfg_;
  Blackboard bb_;
  dds::Link link_;
  std::string origin_;
  dds_entity_t w_state_ = 0, w_stream_ = 0, w_comp_ = 0, w_bridge_ = 0, w_reply_ = 0;
  dds_entity_t r_cmd_ = 0, r_bridge_ = 0, r_state_ = 0, r_stream_ = 0;
  Handle h_published_, h_received_, h_rejected_, h_peers_, h_peers_alive_;
  std::mutex mu_; // outs_ and by_name_
  std::vector<Out> outs_;
  std::map<std::string, std::size_t> by_name_;
  std::vector<std::unique_ptr<Worker>> workers_;
  std::atomic<std::uint64_t> published_{0}, received_{0}, rejected_{0};
  std::uint32_t components_ = 0;
  std::tuple<std::uint64_t, std::uint64_t, std::uint64_t, std::uint32_t> last_counters_{};
  std::map<std::string, std::string> comp_fp_;
  std::map<std::string, bool> peer_origin_;
  std::map<std::string, std::pair<std::string, std::uint64_t>>
      applied_; // name -> (origin, seq) last taken in
  std::mutex applied_mu_;
  std::string last_peers_ = "-";
  std::deque<std::pair<std::string, std::shared_ptr<fb_dds_Reply>>> recent_;
  std::mutex log_mu_;
  std::set<std::string> logged_;
  std::mutex bad_mu_; // bad_ and bad_last_, written on Cyclone's receive thread
  std::uint64_t bad_ = 0, bad_counted_ = 0, bad_logged_ = 0;
  std::string bad_last_;
  std::int64_t next_bad_log_ns_ = 0;
  fb_dds_Bridge info_{};
  fb_dds_NameT allow_[16];
  std::uint64_t started_ns_ = std::uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                std::chrono::system_clock::now().time_since_epoch())
                                                .count());
  std::atomic<bool> dead_{false};
  pid_t fbd_pid_ = bb_.daemon_info().pid; // fbd owns the segment for its whole life
};

} // namespace

int main(int argc, char **argv) {
  CLI::App app{
      "fb-bridge: a blackboard on Cyclone DDS (remote monitoring, components on another machine)"};
  Bridge::Config cfg;
  cfg.bb_name = Blackboard::default_name();
  std::vector<std::string> pub, sub, mir;
  std::string image = "jpeg";
  app.add_option("-b,--blackboard", cfg.bb_name, "the local blackboard");
  app.add_option("--domain", cfg.dds.domain, "DDS domain id")->check(CLI::Range(0, 230));
  app.add_flag("--loopback", cfg.dds.loopback,
               "use the shipped loopback configuration (127.0.0.1, no multicast)");
  app.add_option("--publish", pub, "send changes of matching variables; GLOB@HZ caps the rate");
  app.add_option("--subscribe", sub,
                 "take in matching variables from other bridges (needs --allow-write)");
  app.add_option("--mirror", mir, "both --publish and --subscribe");
  app.add_option("--allow-write", cfg.allow,
                 "names (and VERB:TARGET commands) the network may write here");
  app.add_option("--image", image, "how images travel: jpeg or raw")
      ->check(CLI::IsMember({"jpeg", "raw"}));
  app.add_option("--jpeg-quality", cfg.quality, "JPEG quality, 1..100")->check(CLI::Range(1, 100));
  app.add_option("--image-hz", cfg.image_hz, "rate cap of images without their own @HZ")
      ->check(CLI::Range(0.1, 1000.0));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-bridge");
  }
  cfg.jpeg = image == "jpeg";
  std::string err;
  for (auto [list, opt, dst] : {std::tuple{&pub, "--publish", &cfg.publish},
                                std::tuple{&sub, "--subscribe", &cfg.subscribe},
                                std::tuple{&mir, "--mirror", &cfg.publish}}) {
    for (auto &s : *list) {
      Pattern p;
      if (!parse_pattern(opt, s, p, err)) {
        std::fprintf(stderr, "fb-bridge: %s\n", err.c_str());
        return 1;
      }
      dst->push_back(p);
      if (dst == &cfg.publish && list == &mir)
        cfg.subscribe.push_back(p);
    }
  }
  if (!cfg.subscribe.empty() && cfg.allow.empty())
    std::fprintf(stderr,
                 "fb-bridge: warning: --subscribe/--mirror without --allow-write: every sample "
                 "taken from the network will be rejected (add --allow-write GLOB)\n");
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  auto bb = Blackboard::attach(cfg.bb_name, "fb-bridge");
  if (!bb) {
    std::fprintf(stderr, "fb-bridge: %s\n", bb.message().c_str());
    return 4;
  }
  auto link = dds::open(cfg.dds);
  if (!link) {
    std::fprintf(stderr, "fb-bridge: %s\n", link.message().c_str());
    return 1;
  }
  Bridge br(cfg, std::move(*bb), *link);
  if (!br.ok()) {
    std::fprintf(stderr, "fb-bridge: cannot create the DDS readers and writers\n");
    return 1;
  }
  auto join = [](auto &v) {
    std::string s;
    for (auto &x : v) {
      if constexpr (std::is_same_v<std::decay_t<decltype(x)>, Pattern>)
        s += " " + x.glob + (x.max_hz > 0 ? "@" + std::to_string(x.max_hz) : "");
      else
        s += " " + x;
    }
    return s.empty() ? std::string(" (none)") : s;
  };
  std::fprintf(
      stderr,
      "fb-bridge: blackboard '%s' on DDS domain %u%s; publish%s; subscribe%s; allow-write%s\n",
      cfg.bb_name.c_str(), cfg.dds.domain, cfg.dds.loopback ? " (loopback)" : "",
      join(cfg.publish).c_str(), join(cfg.subscribe).c_str(), join(cfg.allow).c_str());
  int rc = br.run();
  dds_delete(link->participant);
  return rc;
}
