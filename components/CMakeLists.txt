# fb_component: the component runtime (a component = one process; see fb/component.hpp).
# components/: the runtime (runtime/), the launcher (launch/), the FollowBall behaviour
# (followball/) and its evaluation harness (eval/).
add_library(fb_component STATIC runtime/src/component.cpp runtime/src/contract.cpp
                                runtime/src/runtime.cpp runtime/src/loop.cpp runtime/src/step_order.cpp)
target_include_directories(fb_component PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/runtime/include>
                                               $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# CLI11 and nlohmann_json are header-only and used inside the runtime alone (the command line; the
# contract's JSON): a component author never needs them.
find_package(nlohmann_json REQUIRED)
# The codec's header-only part (a parameter's JSON), from the build tree: not installed.
target_include_directories(fb_component PRIVATE ${CMAKE_SOURCE_DIR}/shm_blackboard/codec/include)
target_link_libraries(fb_component PUBLIC fb_blackboard fb_log PRIVATE $<BUILD_INTERFACE:CLI11::CLI11>
                                                          $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
set_target_properties(fb_component PROPERTIES EXPORT_NAME component POSITION_INDEPENDENT_CODE ON)

find_package(tomlplusplus REQUIRED)
add_library(fb_launch_file STATIC launch/launch_file.cpp launch/launch_writer.cpp)
target_include_directories(fb_launch_file PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/launch)
target_link_libraries(fb_launch_file PUBLIC fb_blackboard tomlplusplus::tomlplusplus)
target_compile_definitions(fb_launch_file PRIVATE FB_SHARE_FROM_BIN="${FB_SHARE_FROM_BIN}")
add_library(fb_launcher STATIC launch/launcher.cpp launch/reaper.cpp)
target_link_libraries(fb_launcher PUBLIC fb_launch_file fb_blackboard fb_log PRIVATE nlohmann_json::nlohmann_json)
add_executable(fb-launch launch/fb_launch.cpp)
target_link_libraries(fb-launch PRIVATE fb_launcher CLI11::CLI11)

# The FollowBall behaviour: its pure parts (the ball detector, the PID, the walk axis) as the
# library fb_followball that tests and the benchmark link, and five components, one process each.
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
add_library(fb_followball INTERFACE)
target_include_directories(fb_followball INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/followball)
target_link_libraries(fb_followball INTERFACE fb_component fb_nao_io)
foreach(c ball_perception head turn go_straight follow_ball)
  string(REPLACE "_" "" exe ${c})
  add_executable(fb-${exe} followball/${c}.cpp)
  target_link_libraries(fb-${exe} PRIVATE fb_followball)
endforeach()
target_link_libraries(fb-ballperception PRIVATE fb_nao_frame ${OpenCV_LIBS})
# The walking engine: the legs' kinematics and the step generator (pure, tested alone), and the
# Walk component that drives the body's joints with them (fb/nao/joints.hpp).
add_library(fb_walk STATIC motion/walk/kinematics.cpp motion/walk/gait.cpp)
target_include_directories(fb_walk PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/motion)
target_link_libraries(fb_walk PUBLIC fb_nao_io)
add_executable(fb-walk motion/walk.cpp)
target_link_libraries(fb-walk PRIVATE fb_component fb_walk fb_nao_io)
# The body's joints (fb/nao/joints.hpp): the standing posture, held at LoLA's cycle.
add_executable(fb-posture motion/posture.cpp)
target_link_libraries(fb-posture PRIVATE fb_component fb_nao_io)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
# The referee fb-eval adds to each run (a component: it steps in lockstep after the behaviour).
add_executable(fb-judge eval/judge.cpp)
target_link_libraries(fb-judge PRIVATE fb_component fb_nao_io)
if(FB_BUILD_SIM) # fb-eval runs fb-sim, and reads its scenario files for the oracle
  add_library(fb_eval STATIC eval/scenarios.cpp eval/runner.cpp eval/report.cpp)
  target_include_directories(fb_eval PUBLIC eval)
  target_link_libraries(fb_eval PUBLIC fb_blackboard fb_sim_scenario fb_nao_io fb_launch_file ${OpenCV_LIBS})
  target_link_libraries(fb_eval PRIVATE nlohmann_json::nlohmann_json) # a JSON string's escapes
  add_executable(fb-eval eval/fb_eval.cpp)
  target_link_libraries(fb-eval PRIVATE fb_eval fb_log CLI11::CLI11)
  add_dependencies(fb-eval fb-judge fb-launch)
endif()
