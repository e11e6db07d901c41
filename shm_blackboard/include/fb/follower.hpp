// fb::Follower: every variable a filter takes, present and future, followed by WaitSet threads
// (128 variables each, a WaitSet's capacity; or a thread of its own where serving one is slow).
// What fb-bridge, fb-record and fb-web each did by hand, once: the scan for new variables, a
// variable removed and declared again followed anew, and the attach-then-read race closed: a
// worker reads a variable right after attaching to it, so a write made between the scan and the
// attach is never lost (the bridge lost it once: a camera switch never reached the robot).
//
//   struct Printer : fb::Follower::Worker {
//     const fb::Blackboard &bb;
//     explicit Printer(const fb::Blackboard &b) : bb(b) {}
//     bool changed(fb::Handle h) override {
//       auto s = bb.read(h);
//       if (s && s->seq)
//         std::printf("%s\n", fb::to_string(s->value).c_str());
//       return s || s.code() != fb::Errc::removed; // false: it is gone
//     }
//   };
//   fb::Follower f(bb, {.select = [](const fb::VarInfo &v) { return v.name.starts_with("Ball"); },
//                       .make_worker = [&](fb::Follower::Lane) {
//                         return std::make_unique<Printer>(bb); }});
//   while (running) { f.scan(); bb.wait_gone(fb::after(100ms)); }
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "fb/blackboard.hpp"
#include "fb/subscription.hpp"

namespace fb {

class Follower {
public:
  // How one worker thread serves the variables it follows: one object per worker thread, made by
  // Hooks::make_worker, called on that thread only.
  class Worker {
  public:
    virtual ~Worker() = default;
    // First on the worker's thread (a priority to lower, say).
    virtual void started() {}
    // Right after the worker attached h (the race closed: a write since the scan is read now),
    // then after each write of h or of the source it is connected to. false: h is gone (removed);
    // the worker detaches it and has room for another.
    virtual bool changed(Handle h) = 0;
    // After each wake (writes, or the deadline) with the handles the worker follows: what is due
    // by time (a rate-capped change, a resend) is done here. Returns when to wake at the latest.
    virtual Deadline woke(const std::vector<Handle> &mine);
    // Once, when the worker ends (stop(), or the blackboard shut down), on its thread.
    virtual void ended(const std::vector<Handle> &mine) { (void)mine; }
  };
  // How a variable is followed: by a worker shared with up to 127 others, by a worker of its own,
  // or not by a worker at all (the caller reads it itself: a lockstep recorder, a camera loop).
  enum class Lane : std::uint8_t { shared, alone, none };
  struct Hooks {
    // Which variables to follow (on the scanning thread).
    std::function<bool(const VarInfo &)> select;
    // A selected variable appears (new, or declared again after it was removed: a new handle):
    // on the scanning thread, before any worker sees it. Returns its lane.
    std::function<Lane(const VarInfo &, Handle)> added;
    // A worker for a lane (shared or alone).
    std::function<std::unique_ptr<Worker>(Lane)> make_worker;
  };
  // wake: how long a worker waits at the most when Worker::woke does not say.
  static constexpr std::chrono::milliseconds kWake{100};

  Follower(const Blackboard &bb, Hooks hooks);
  ~Follower(); // stop()
  Follower(const Follower &) = delete;
  Follower &operator=(const Follower &) = delete;

  // Lists the blackboard and hands what is new to added() and the workers; returns the listing
  // (all variables, selected or not) for callers that show them. One thread calls it: the
  // caller's loop, every period or tick.
  std::vector<VarInfo> scan();
  // Joins the workers (each ran ended()). Idempotent.
  void stop();
  // A worker saw the blackboard shut down.
  bool blackboard_gone() const { return gone_; }
  std::size_t workers() const;

private:
  struct Thread {
    std::unique_ptr<Worker> w;
    Lane lane = Lane::shared;
    std::mutex m;
    std::vector<Handle> incoming;
    std::atomic<std::size_t> count{0}; // handed to it, not yet detached
    std::thread t;
  };
  void run(Thread &t);
  void hand(Handle h, Lane lane);

  const Blackboard &bb_;
  Hooks hooks_;
  std::map<std::string, Handle> known_; // the scanning thread's alone
  mutable std::mutex mu_;               // threads_
  std::vector<std::unique_ptr<Thread>> threads_;
  std::atomic<bool> stop_{false}, gone_{false};
};

} // namespace fb
