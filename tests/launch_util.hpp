// Launching the FollowBall tree from a test (the tests that link fb_launch_file include this).
#pragma once

#include "fb_test_util.hpp"
#include "launch_file.hpp"

namespace fbtest {

// The five FollowBall components, FollowBall activated, on an existing lockstep blackboard
// (fb-launch --attach; the simulator is the test's to start). On a wall-clock blackboard with
// lockstep = false; with activate = false they only register (the test activates).
inline Child launch_followball(const Fbd &fbd, bool lockstep = true, bool activate = true) {
  std::string file = "/tmp/" + unique_name("components") + ".toml";
  std::ofstream(file) << fb::launch::write_launch(fb::launch::followball_tree(lockstep, activate));
  Child c({bin("fb-launch"), file, "--name", fbd.name(), "--attach"});
  auto bb = fbd.attach("probe");
  EXPECT_TRUE(eventually([&] {
    auto fb = fb::component(bb, "FollowBall");
    return fb && (!activate || fb->state == fb::ComponentState::active);
  }));
  unlink(file.c_str());
  return c;
}

} // namespace fbtest
