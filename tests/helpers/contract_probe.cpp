// What a component's declarations refuse at compile time. tests/CMakeLists.txt compiles this
// file as it is (it must compile: the control) and once per FB_PROBE_* variant, and expects the
// compiler's error to name the rule that was broken.
#include "fb/component.hpp"

class Probe : public fb::Component {
public:
  void step() override {}

private:
#if defined(FB_PROBE_BAD_NAME) // a misspelt port: a space for the '/'
  fb::Input<double> pan_{this, "Head pan", "horizontal error", { -1, 1 }};
#elif defined(FB_PROBE_BAD_DEFAULT) // a default outside its range
  fb::Param<double> kp_{this, "kp", {30.0, 0, 20}, "proportional gain"};
#elif defined(FB_PROBE_BAD_RANGE)   // a range upside down
  fb::Output<double> yaw_{this, "HeadYaw/velocity", "rad/s", { 8.27, -8.27 }};
#else
  fb::Input<double> pan_{this, "Head/pan", "horizontal error", {-1, 1}};
  fb::Param<double> kp_{this, "kp", {2.0, 0, 20}, "proportional gain"};
  fb::Output<double> yaw_{this, "HeadYaw/velocity", "rad/s", {-8.27, 8.27}};
#endif
};

Probe probe; // odr-used, so every initialiser is compiled
