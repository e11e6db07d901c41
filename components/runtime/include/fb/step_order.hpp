// The step order within a lockstep tick, derived from the contracts (B-Human derives its module
// order from REQUIRES/PROVIDES the same way): a component that writes a variable steps before
// every component that reads it, so a decision reaches the controllers it commands in the same
// tick. A contract's `order` is a floor (a referee that must come last says 9). The runtime
// computes its own order when it is activated, from the contracts of the components registered
// then, and publishes it as Name/step_order.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fb {

struct Contract;

// What one component reads and writes (full variable names), and its declared floor.
struct Dataflow {
  std::string name;
  int floor = 0;
  std::vector<std::string> reads, writes;
};

Dataflow dataflow_of(const Contract &c);
// From a published Name/contract (contract_json's output); nothing if it is not one.
std::optional<Dataflow> parse_dataflow(std::string_view contract_json);

struct StepOrders {
  std::map<std::string, int> order;
  // Names on a cycle of writers and readers: they keep their floors, and so does everything
  // downstream of them (the cycle is reported, not guessed at).
  std::vector<std::string> cycle;
};
// order(B) = max(floor(B), order(A) + 1 for every A that writes what B reads), A != B.
StepOrders step_orders(const std::vector<Dataflow> &components);

} // namespace fb
