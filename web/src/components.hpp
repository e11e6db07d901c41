// The page's two kinds of JSON that are not a variable's message: the components (what `fbctl ps`,
// `tree` and `info` show, in one document) and the steering commands with their replies.
#pragma once

#include <string>
#include <vector>

#include "fb/blackboard.hpp"

namespace fb::web {

// {"clock":"wall|external","now_ns":T,"components":[{name, state, pid, alive, hung, freq_hz,
//  actuators, holders:[{name,component}], activations, stats:{rate_hz, jitter_us_p99,
//  step_us_mean, cpu_pct, overruns, steps, write_errors} (null figures unless stepping),
//  contract:{doc, inputs, outputs, children, ...},
//  params:[{name,type,default,min,max,doc,value}]}], "links":[{src,dst,gain,offset}]}
std::string components_json(const Blackboard &bb);

struct Reply {
  bool ok = false;
  int code = 0; // fbctl's exit status for the same refusal (0, 1, 2, 3, 4)
  std::string message;
};

// One steering command from a client, as JSON text:
//   {"verb":"activate"|"modulate","component":C,"params":{P:V,...,"freq":HZ}}
//   {"verb":"deactivate","component":C}
//   {"verb":"connect","src":S,"dst":D,"gain":G,"offset":O}   {"verb":"disconnect","dst":D}
//   {"verb":"set","name":N,"value":V}
// It runs only if allow (--allow-write) names it as fb-bridge's does: VERB:C, connect:D,
// disconnect:D, or N for set. Never throws: malformed JSON is a reply too.
Reply steer(Blackboard &bb, const std::vector<std::string> &allow, const std::string &bb_name,
            const std::string &command);
// The target allow must match for a command (empty when the command names none).
std::string steer_target(const std::string &verb, const std::string &component,
                         const std::string &name, const std::string &dst);
bool allowed(const std::vector<std::string> &allow, const std::string &target);

} // namespace fb::web
