// The component runtime's inside (run_component's process): private to components/runtime/src/.
// runtime.cpp: the command line, signals, attaching and registering (a session); loop.cpp: the
// state loop and the stepping; contract.cpp: the contract assembled from the typed members, and its
// JSON; stats.hpp: the step statistics.
#pragma once

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>

#include "fb/component.hpp"
#include "fb/runtime_protocol.hpp"

namespace fb {

// Exit statuses of a component process (see fb/component.hpp).
enum Exit { kOk = 0, kBadInput = 1, kRefused = 3, kGone = 4 };

inline const char *prog() {
  return program_invocation_short_name;
}

// "./x" names a variable under the component's own name (so --name instances do not collide).
inline std::string full(const std::string &comp, const std::string &var) {
  return var.rfind("./", 0) == 0 ? comp + "/" + var.substr(2) : var;
}

// The typed members' declarations added to the contract, their references checked against it
// (contract.cpp). Before the process attaches: one line and exit 1 for what is wrong.
Status complete_contract(const std::vector<detail::Binding *> &bs, Contract &k);

class Stats;

class Runtime {
public:
  static int run(int argc, char **argv, Contract contract, std::unique_ptr<Component> comp);
  static int run(const RunOptions &o, Contract contract, std::unique_ptr<Component> comp);

private:
  // The signal thread and main share the current attachment: the thread unregisters the
  // component (which wakes the main loop); main never unmaps a segment while the thread is in
  // it (a lock held in memory that is no longer mapped when the thread dies is never handed on).
  struct Shutdown {
    std::string name;
    std::mutex mu;
    Blackboard *bb = nullptr;
    bool unregistered = false;
    std::atomic<bool> stop{false};
    void on_signal(sigset_t mask) {
      int s = 0;
      sigwait(&mask, &s);
      {
        std::lock_guard<std::mutex> g(mu);
        stop = true;
        if (bb && !unregistered)
          (void)unregister_component(*bb, name); // fbd gone: nothing to undo
        unregistered = true;
      }
      // A step that never returns must not keep the process alive: the launcher waits on us.
      std::this_thread::sleep_for(std::chrono::seconds(2));
      std::fprintf(stderr, "%s: step() did not return within 2 s of %s; exiting\n", prog(),
                   strsignal(s));
      std::_Exit(0);
    }
    void use(Blackboard &b) {
      std::lock_guard<std::mutex> g(mu);
      bb = &b;
      unregistered = stop.load();
    }
    void detach(Blackboard &b) {
      std::lock_guard<std::mutex> g(mu);
      if (bb == &b && !unregistered)
        (void)unregister_component(b, name); // fbd gone: nothing to undo
      bb = nullptr;
    }
    void finish() { std::lock_guard<std::mutex> g(mu); } // the thread is out of any segment
  };

  // runtime.cpp
  static Status instantiate(const RunOptions &o, Contract &k, Component &comp);
  static Result<Blackboard> attach(const RunOptions &o, const std::string &n, bool first,
                                   Shutdown &sd);
  static int session(Blackboard &bb, Component &comp, const Contract &contract, const RunOptions &o,
                     Shutdown &sd);
  static void bind(Component &comp);
  static int step_order(Blackboard &bb, const Contract &k);
  static std::string gone_line(Blackboard &bb);
  static void publish_contract(Blackboard &bb, const Contract &c);
  // loop.cpp
  static int loop(Blackboard &bb, Component &c, const Contract &k, const RunOptions &o,
                  Stats &stats, std::atomic<bool> &stop);
  template <class F>
  static int guarded(Blackboard &bb, const Contract &k, const char *what, F &&fn);
  static std::uint32_t heartbeat_ms(const RunOptions &o, double hz);
  static int active(Blackboard &bb, Component &c, const Contract &k, const RunOptions &o,
                    Handle state_h, Handle freq_h, Stats &stats, std::atomic<bool> &stop);
};

} // namespace fb
