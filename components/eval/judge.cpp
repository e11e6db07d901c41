// Judge: fb-eval's referee, a component stepping at 100 Hz after every other one (order 9), so in
// lockstep it sees each 10 ms tick once the behaviour has stepped. It counts the ticks in which
// Turn and GoStraight are both active (the activation tree must never allow it: both hold
// `legs`) and those in which the neck is outside its range (from HeadYaw/position and
// HeadPitch/position, the robot backend's ground truth). The backend itself knows no behaviour
// component by name.
#include "fb/component.hpp"
#include "fb/nao/io.hpp"

using namespace fb;

class Judge : public Component {
public:
  static Contract contract() {
    return {.name = "Judge",
            .doc = "counts Turn/GoStraight overlaps and head limit violations, per tick",
            .freq_hz = 100,
            .order = 9};
  }
  Status on_activate() override {
    overlap_out_.write(overlap_);
    violations_out_.write(violations_);
    return {};
  }
  void step() override {
    if (active(turn_) && active(go_))
      overlap_out_.write(++overlap_);
    // rad: the articulated Nao's head, sweeping at full speed, presses into its compliant end
    // stops (measured: 0.013 rad past HeadPitch's 0.515, 0.010 past HeadYaw's -2.0857).
    constexpr double kSlack = 0.02;
    auto y = yaw_.read(), p = pitch_.read(); // never written: not a violation
    bool out =
        (y && (y->value < nao::kHeadYawMin - kSlack || y->value > nao::kHeadYawMax + kSlack)) ||
        (p && (p->value < nao::kHeadPitchMin - kSlack || p->value > nao::kHeadPitchMax + kSlack));
    if (out)
      violations_out_.write(++violations_);
  }

private:
  static bool active(const Input<std::string> &state) { return state.value_or("") == "active"; }
  Input<std::string> turn_{this, "Turn/state", "Turn's state"};
  Input<std::string> go_{this, "GoStraight/state", "GoStraight's state"};
  Input<double> yaw_{this, nao::kHeadYawPosition, "rad"};
  Input<double> pitch_{this, nao::kHeadPitchPosition, "rad"};
  Output<std::int64_t> overlap_out_{this, "./overlap_cycles",
                                    "ticks with Turn and GoStraight active"};
  Output<std::int64_t> violations_out_{this, "./head_limit_violations",
                                       "ticks with the neck out of range"};
  std::int64_t overlap_ = 0, violations_ = 0;
};

int main(int argc, char **argv) {
  return run_component<Judge>(argc, argv);
}
