#include "fb/follower.hpp"

#include "fb/waitset.hpp"

namespace fb {

Deadline Follower::Worker::woke(const std::vector<Handle> &) {
  return after(kWake);
}

Follower::Follower(const Blackboard &bb, Hooks hooks) : bb_(bb), hooks_(std::move(hooks)) {}

Follower::~Follower() {
  stop();
}

std::vector<VarInfo> Follower::scan() {
  auto list = bb_.list("*");
  std::map<std::string, Handle> now;
  for (auto &v : list) {
    if (hooks_.select && !hooks_.select(v))
      continue;
    // By handle, not by name: a variable removed and declared again between two scans is another
    // variable (its generation differs), and its old handle reads as removed.
    auto h = bb_.find(v.name);
    if (!h)
      continue; // removed since the listing
    now[v.name] = *h;
    auto k = known_.find(v.name);
    if (k != known_.end() && k->second == *h)
      continue;
    Lane lane = hooks_.added ? hooks_.added(v, *h) : Lane::shared;
    if (lane != Lane::none)
      hand(*h, lane);
  }
  known_ = std::move(now); // what is no longer listed is forgotten: declared again, it is new
  return list;
}

void Follower::hand(Handle h, Lane lane) {
  std::lock_guard lk(mu_);
  if (stop_)
    return; // stop() has joined the workers: none may start after it
  Thread *room = nullptr;
  if (lane == Lane::shared)
    for (auto &t : threads_)
      if (!room && t->lane == Lane::shared && t->count < WaitSet::kCapacity)
        room = t.get();
  if (!room) {
    auto t = std::make_unique<Thread>();
    t->lane = lane;
    t->w = hooks_.make_worker(lane);
    room = t.get();
    threads_.push_back(std::move(t));
    room->t = std::thread([this, room] { run(*room); });
  }
  ++room->count;
  std::lock_guard tl(room->m);
  room->incoming.push_back(h);
}

void Follower::run(Thread &t) {
  Worker &w = *t.w;
  w.started();
  WaitSet ws(bb_);
  std::vector<Handle> mine;
  auto serve = [&](Handle h) {
    if (w.changed(h))
      return;
    ws.detach(h);
    std::erase(mine, h);
    --t.count;
  };
  while (!stop_) {
    std::vector<Handle> fresh;
    {
      std::lock_guard lk(t.m);
      fresh.swap(t.incoming);
    }
    for (Handle h : fresh) {
      // Attach first, then read: a write after the attach wakes the wait below, one before it
      // is what this read sees.
      if (!ws.attach(h)) {
        --t.count; // cannot happen below kCapacity; never counted as followed
        continue;
      }
      mine.push_back(h);
      serve(h);
    }
    auto got = ws.wait(w.woke(mine));
    if (!got) {
      gone_ = true; // the blackboard shut down
      break;
    }
    for (Handle h : *got)
      serve(h);
  }
  w.ended(mine);
}

void Follower::stop() {
  stop_ = true;
  std::vector<std::unique_ptr<Thread>> ts;
  {
    std::lock_guard lk(mu_);
    ts.swap(threads_);
  }
  for (auto &t : ts)
    if (t->t.joinable())
      t->t.join();
}

std::size_t Follower::workers() const {
  std::lock_guard lk(mu_);
  return threads_.size();
}

} // namespace fb
