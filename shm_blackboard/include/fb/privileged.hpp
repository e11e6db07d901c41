// What only some processes do, apart from the user API of fb/blackboard.hpp (and not installed
// with the SDK): drive an external clock (a simulator, a replay, a video backend), write a
// replica of another blackboard's value (the bridge), write past an actuator's holder (the
// operator's `fbctl set --force`). A component never needs them; keeping them out of Blackboard's
// public surface means an attachment to a lockstep board cannot step its clock by accident.
#pragma once

#include <cstdint>

#include "fb/blackboard.hpp"

namespace fb {

struct Privileged {
  // External clock only: sets the time to t_ns, releases every periodic subscriber due by then
  // and, for lockstep ones, returns once all of them have ack()ed.
  static Status step_clock_to(Blackboard &bb, std::uint64_t t_ns, Deadline deadline = kForever) {
    return bb.step_clock_to(t_ns, deadline);
  }
  // A value first written on another blackboard, with the stamp given (the bridge's: when it
  // arrived) and, if the origin's seq is ahead of this variable's, its seq (seqs never go back).
  static Status write_replica(Blackboard &bb, Handle h, const Value &v, std::uint64_t origin_seq,
                              std::uint64_t origin_stamp_ns) {
    return bb.write_replica(h, v, origin_seq, origin_stamp_ns);
  }
  // An operator's write past an actuator's holder: allowed, counted in the actuator and logged
  // by fbd. Everything else is as write().
  static Status write_forced(Blackboard &bb, Handle h, const Value &v) {
    return bb.write_forced(h, v);
  }
  // The write before h's latest, while the blackboard still holds it (its second buffer, until
  // the next write starts): what a recorder one write late reads instead of losing it.
  // Errc::not_found once it is gone.
  static Result<Sample> read_before(const Blackboard &bb, Handle h) { return bb.read_before(h); }
};

} // namespace fb
