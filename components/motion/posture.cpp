// Posture: takes the body to the standing posture and holds it there, one joint command every
// LoLA cycle (the joint loop closed through the blackboard, as a walking engine will run it).
// On activation it blends from where the joints are to the posture over blend_s, as NAOqi's
// goToPosture does; stiffness sets every joint's (0 lets the body go limp: it falls).
#include <algorithm>
#include <cmath>

#include "fb/component.hpp"
#include "fb/nao/actuators.hpp"
#include "fb/nao/joints.hpp"

using namespace fb;

class Posture : public Component {
public:
  static Contract contract() {
    return {.name = "Posture",
            .doc = "holds the standing posture at the joints (LoLA's 83 Hz)",
            .freq_hz = 1 / nao::kCycle,
            .actuators = {nao::body()}};
  }
  Status on_activate() override {
    auto q = position_.value_or({});
    if (q.size() == nao::v6::kJoints)
      std::copy(q.begin(), q.end(), from_.begin());
    else
      from_ = nao::kStandPosture;
    start_ = now_s();
    return {};
  }
  void step() override {
    const double b = blend_s_, a = b > 0 ? std::clamp((now_s() - start_) / b, 0.0, 1.0) : 1.0;
    std::vector<double> cmd(nao::v6::kJoints);
    for (std::size_t j = 0; j < cmd.size(); ++j)
      cmd[j] = from_[j] + a * (nao::kStandPosture[j] - from_[j]);
    command_.write(cmd);
    stiffness_.write(std::vector<double>(nao::v6::kJoints, stiff_));
  }

private:
  Input<std::vector<double>> position_{this, nao::kJointPosition, "25 rad, LoLA's order"};
  Output<std::vector<double>> command_{this, nao::kJointCommand, "25 rad"};
  Output<std::vector<double>> stiffness_{this, nao::kJointStiffness, "25, 0..1"};
  Param<double> stiff_{this, "stiffness", {1.0, 0, 1}, "every joint's, 0..1"};
  Param<double> blend_s_{
      this, "blend_s", {1.0, 0, 10}, "seconds from the joints' positions to the posture"};
  nao::JointVector from_{};
  double start_ = 0;
};

int main(int argc, char **argv) {
  return run_component<Posture>(argc, argv);
}
