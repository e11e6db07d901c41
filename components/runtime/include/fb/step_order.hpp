// The step order within a lockstep tick, derived from the contracts and the live links (B-Human
// derives its module order from REQUIRES/PROVIDES the same way): a component that writes a
// variable steps before every component that reads it, or reads a link from it (Head/pan <-
// BallPerception/x puts BallPerception first), so a decision reaches the controllers it commands
// in the same tick. A contract's `order` is a floor (a referee that must come last says 9). One
// derivation, from what the blackboard holds (registered contracts, links): the runtime takes its
// own order from it when it is activated and publishes it as Name/step_order; `fbctl order` shows
// the whole table and which published order is out of date.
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
  std::map<std::string, std::vector<std::string>> after; // the writers of what each reads
  // Names on a cycle of writers and readers: they keep their floors, and so does everything
  // downstream of them (the cycle is reported, not guessed at).
  std::vector<std::string> cycle;
};
// A link dst <- src: a reader of dst reads src.
struct Link {
  std::string dst, src;
};
// order(B) = max(floor(B), order(A) + 1 for every A that writes what B reads), A != B.
StepOrders step_orders(const std::vector<Dataflow> &components,
                       const std::vector<Link> &links = {});

class Blackboard;
// The components registered on bb (their published contracts; not-running and crashed ones
// left out) and its links, ordered. `self`: a contract to use in place of its published one.
struct StepTable {
  std::vector<Dataflow> components;
  std::vector<Link> links;
  StepOrders orders;
};
StepTable step_table(const Blackboard &bb, const Contract *self = nullptr);

} // namespace fb
