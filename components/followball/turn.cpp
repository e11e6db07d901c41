// Turn: Turn/rotation in [-1,1], -1 turns left, +1 right (the paper's convention), to the walk's
// turn rate.
#include "fb/nao/actuators.hpp"
#include "walk_component.hpp"

using namespace fb;

class Turn : public WalkAxis {
public:
  Turn() : WalkAxis(2, -1.0) {} // wtheta > 0 is left (counter-clockwise)
  static Contract contract() {
    return {.name = "Turn",
            .doc = "turns the robot in place",
            .freq_hz = 5,
            .actuators = {fb::nao::legs()}};
  }

private:
  Gains gains() const override { return {kp_, ki_, max_}; }
  double error() const override { return unit(rotation_); }
  Input<double> rotation_{this, "./rotation", "turn error: -1 left .. 1 right", {-1, 1}};
  Param<double> kp_{this, "kp", {2.0, 0, 20}, "proportional gain"};
  Param<double> ki_{this, "ki", {0.0, 0, 10}, "integral gain"};
  Param<double> max_{this, "max", {1.0, 0, 1}, "largest turn-rate fraction"};
};

int main(int argc, char **argv) {
  return run_component<Turn>(argc, argv);
}
