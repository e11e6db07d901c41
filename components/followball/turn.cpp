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
            .actuators = {fb::nao::legs()},
            .inputs = {{"./rotation", Type::float64, "turn error: -1 left .. 1 right", -1, 1}},
            .outputs = {{std::string(nao::kWalkTarget), Type::vector, "[0, 0, wtheta] fractions"}},
            .params = {{"kp", Type::float64, 2.0, 0, 20, "proportional gain"},
                       {"ki", Type::float64, 0.0, 0, 10, "integral gain"},
                       {"max", Type::float64, 1.0, 0, 1, "largest turn-rate fraction"}}};
  }
};

int main(int argc, char **argv) {
  return run_component<Turn>(argc, argv);
}
