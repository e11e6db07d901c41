// GoStraight: GoStraight/translation in [-1,1], -1 back, +1 ahead, to the walk's forward speed;
// GoStraight/heading in [-1,1] (-1 left, the paper's rotation convention) bends the walk.
#include "fb/nao/actuators.hpp"
#include "walk_component.hpp"

using namespace fb;

class GoStraight : public WalkAxis {
public:
  GoStraight() : WalkAxis(0, 1.0) {}
  static Contract contract() {
    return {.name = "GoStraight",
            .doc = "walks straight ahead or back",
            .freq_hz = 5,
            .actuators = {fb::nao::legs()}};
  }

private:
  Gains gains() const override { return {kp_, ki_, max_}; }
  double error() const override { return unit(translation_); }
  std::optional<double> turn_rate() const override { return -unit(heading_) * steer_max_; }
  Input<double> translation_{this, "./translation", "-1 back .. 1 ahead", {-1, 1}};
  Input<double> heading_{this, "./heading", "steer while walking: -1 left .. 1 right", {-1, 1}};
  Param<double> kp_{this, "kp", {1.0, 0, 20}, "proportional gain"};
  Param<double> ki_{this, "ki", {0.0, 0, 10}, "integral gain"};
  Param<double> max_{this, "max", {1.0, 0, 1}, "largest speed fraction"};
  Param<double> steer_max_{this, "steer_max", {1.0, 0, 1}, "turn-rate fraction at heading = ±1"};
};

int main(int argc, char **argv) {
  return run_component<GoStraight>(argc, argv);
}
