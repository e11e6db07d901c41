// GoStraight: GoStraight/translation in [-1,1], -1 back, +1 ahead, to the walk's forward speed;
// GoStraight/heading in [-1,1] (-1 left, the paper's rotation convention) bends the walk.
#include "fb/nao/actuators.hpp"
#include "walk_component.hpp"

using namespace fb;

class GoStraight : public WalkAxis {
public:
  GoStraight() : WalkAxis(0, 1.0) {}
  static Contract contract() {
    return {
        .name = "GoStraight",
        .doc = "walks straight ahead or back",
        .freq_hz = 5,
        .actuators = {fb::nao::legs()},
        .inputs = {{"./translation", Type::float64, "-1 back .. 1 ahead", -1, 1},
                   {"./heading", Type::float64, "steer while walking: -1 left .. 1 right", -1, 1}},
        .outputs = {{std::string(nao::kWalkTarget), Type::vector, "[vx, 0, wtheta] fractions"}},
        .params = {{"kp", Type::float64, 1.0, 0, 20, "proportional gain"},
                   {"ki", Type::float64, 0.0, 0, 10, "integral gain"},
                   {"max", Type::float64, 1.0, 0, 1, "largest speed fraction"},
                   {"steer_max", Type::float64, 1.0, 0, 1, "turn-rate fraction at heading = ±1"}}};
  }
};

int main(int argc, char **argv) {
  return run_component<GoStraight>(argc, argv);
}
