// fbctl's view of a blackboard through fb-bridge over DDS (fbctl --remote): no shared memory.
// Reads: a snapshot command answered by the bridge (what it publishes), fb_component for the
// activation tree, and the variable topics for watch. Writes: commands the bridge applies where
// its --allow-write lets it; a refusal comes back with the reason.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dds_link.hpp"
#include "fb/activation.hpp"
#include "fb/types.hpp"

namespace fb::remote {

struct BridgeInfo {
  std::string origin, blackboard, host;
  int pid = 0;
  bool alive = false;
  std::uint64_t published = 0, received = 0, rejected = 0;
  std::uint32_t components = 0;
  std::vector<std::string> allow_write;
};

class Client {
public:
  // Waits up to `wait` for a bridge of `blackboard` to show up (Errc::no_daemon if none does).
  static Result<std::unique_ptr<Client>>
  open(const dds::Options &o, const std::string &blackboard,
       std::chrono::milliseconds wait = std::chrono::milliseconds(5000));
  ~Client();

  Result<std::vector<Sample>> snapshot(const std::string &glob);
  Status set(const std::string &name, const Value &v);
  Status activate(const std::string &comp,
                  const std::vector<std::pair<std::string, double>> &params);
  Status deactivate(const std::string &comp, bool force);
  Status modulate(const std::string &comp,
                  const std::vector<std::pair<std::string, double>> &params);
  Status connect(const std::string &src, const std::string &dst, double gain, double offset);
  Status disconnect(const std::string &dst, bool force);
  // The bridge's components (its fb_component instances), once all it announced have arrived.
  Result<std::vector<ComponentInfo>> components();
  std::vector<BridgeInfo> bridges();
  // Calls fn for each sample of these variables (both topics) until fn returns false.
  Status watch(const std::vector<std::string> &names,
               const std::function<bool(const Sample &)> &fn);

private:
  Client() = default;
  Status command(int verb, const std::string &name, const std::string &name2, const Value *v,
                 const std::vector<std::pair<std::string, double>> &params, double gain,
                 double offset, std::vector<Sample> *vars);
  dds::Link link_;
  std::string bb_, me_;
  std::string bridge_;     // the origin of the bridge that answered: the one a watch follows
  bool read_only_ = false; // its permissions refuse the command writer (--security NAME:ro)
  std::uint64_t next_id_ = 1;
  dds_entity_t w_cmd_ = 0, r_reply_ = 0, r_comp_ = 0, r_bridge_ = 0, ws_reply_ = 0;
};

} // namespace fb::remote
