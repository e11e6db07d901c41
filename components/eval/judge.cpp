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
    return {
        .name = "Judge",
        .doc = "counts Turn/GoStraight overlaps and head limit violations, per tick",
        .freq_hz = 100,
        .order = 9,
        .inputs = {{"Turn/state", Type::string, "Turn's state"},
                   {"GoStraight/state", Type::string, "GoStraight's state"},
                   {std::string(nao::kHeadYawPosition), Type::float64, "rad"},
                   {std::string(nao::kHeadPitchPosition), Type::float64, "rad"}},
        .outputs = {{"./overlap_cycles", Type::int64, "ticks with Turn and GoStraight active"},
                    {"./head_limit_violations", Type::int64, "ticks with the neck out of range"}}};
  }
  void on_activate() override {
    turn_ = port("Turn/state");
    go_ = port("GoStraight/state");
    yaw_ = port(std::string(nao::kHeadYawPosition));
    pitch_ = port(std::string(nao::kHeadPitchPosition));
    overlap_h_ = port(name() + "/overlap_cycles");
    violations_h_ = port(name() + "/head_limit_violations");
    (void)bb().write(overlap_h_, overlap_);
    (void)bb().write(violations_h_, violations_);
  }
  void step() override {
    if (active(turn_) && active(go_))
      (void)bb().write(overlap_h_, ++overlap_);
    constexpr double kSlack = 1e-9; // rad
    auto y = bb().read_as<double>(yaw_), p = bb().read_as<double>(pitch_);
    bool out = (y && y->seq &&
                (y->value < nao::kHeadYawMin - kSlack || y->value > nao::kHeadYawMax + kSlack)) ||
               (p && p->seq &&
                (p->value < nao::kHeadPitchMin - kSlack || p->value > nao::kHeadPitchMax + kSlack));
    if (out)
      (void)bb().write(violations_h_, ++violations_);
  }

private:
  bool active(Handle h) {
    auto v = bb().read(h);
    return v && v->seq && to_string(v->value) == "active";
  }
  Handle turn_, go_, yaw_, pitch_, overlap_h_, violations_h_;
  std::int64_t overlap_ = 0, violations_ = 0;
};

int main(int argc, char **argv) {
  return run_component<Judge>(argc, argv);
}
