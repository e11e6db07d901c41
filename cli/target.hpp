// fbctl's verbs against one blackboard, on its shared memory (local) or through its fb-bridge
// over DDS (--remote): one interface, two implementations, so a verb means the same either way.
// Every verb prints its result and throws Fail (fbctl_common.hpp) when it cannot go on.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace fb::cli {

class Target {
public:
  virtual ~Target() = default;
  // Variables.
  virtual void ls(const std::string &glob, bool lng) = 0;
  virtual void get(const std::vector<std::string> &names, bool lng, const std::string &png) = 0;
  // A new variable only with declare.
  virtual void set(const std::string &name, const std::string &value, const std::string &type,
                   bool force, bool declare) = 0;
  virtual void remove(const std::string &name, bool force) = 0;
  virtual void watch(const std::vector<std::string> &names, double hz, int count) = 0;
  virtual void hz(const std::string &name, int window, double duration) = 0;
  virtual void wait(const std::string &name, const std::string &until, double timeout) = 0;
  // Components; freq_hz 0 keeps the frequency.
  virtual void ps() = 0;
  virtual void tree(bool watch) = 0;
  // The step order within a lockstep tick (fb/step_order.hpp): computed now, and as published.
  virtual void order() = 0;
  virtual void info(const std::string &comp) = 0;
  virtual void activate(const std::string &comp, const std::vector<std::string> &kvs,
                        double freq_hz) = 0;
  // The caller's own hold (fb::operator_deactivate), or with force every hold.
  virtual void deactivate(const std::string &comp, bool force) = 0;
  virtual void modulate(const std::string &comp, const std::vector<std::string> &kvs) = 0;
  // Links.
  virtual void connect(const std::string &src, const std::string &dst, double gain,
                       double offset) = 0;
  // Refused for an active component's variable unless force (fb::operator_disconnect).
  virtual void disconnect(const std::string &dst, bool force) = 0;
  virtual void links() = 0;
  // The whole blackboard.
  virtual void dump(const std::string &glob) = 0;
  virtual void load(const std::string &file) = 0;
  virtual void daemon() = 0;
  // The blackboard's log (fb/log.hpp): NAME a glob of writers, level the least shown.
  virtual void log(const std::string &name, const std::string &level, bool follow, int count) = 0;
};

// On ctx().bb's shared memory (attached on first use).
std::unique_ptr<Target> local_target();
// Through the fb-bridge of ctx().bb on DDS domain ctx().domain (found on first use).
std::unique_ptr<Target> remote_target();

} // namespace fb::cli
