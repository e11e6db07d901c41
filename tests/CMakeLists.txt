find_package(GTest REQUIRED)
include(GoogleTest)
# The tests' own code at -O1 in Release (record_test.cpp: 26 s at -O3, 16 s at -O1): what they
# test is the libraries and programs, built as they ship; nothing here is timed (scripts/bench is).
add_compile_options($<$<CONFIG:Release>:-O1>)
# Not those that compute in their own process (a world, the gait, the detector: Eigen's and
# Simbody's inline code is compiled here): at -O1 they ran up to twice as long.
set_source_files_properties(sim_test.cpp walk_test.cpp nao_body_test.cpp ballperception_test.cpp
                            PROPERTIES COMPILE_OPTIONS $<$<CONFIG:Release>:-O3>)

# Tier unit: pure logic, no fbd, no other process.
add_executable(unit_test unit_test.cpp)
target_link_libraries(unit_test PRIVATE fb_blackboard fb_launch_file fb_sim_scenario fb_followball
                                        fb_bridge GTest::gtest_main)
gtest_discover_tests(unit_test DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60 LABELS unit)
add_executable(walk_test walk_test.cpp)
target_link_libraries(walk_test PRIVATE fb_walk GTest::gtest_main)
# 180 s: the gait test takes ~20 s under ASan at -O0 (Eigen uninlined), 1 s in Release.
gtest_discover_tests(walk_test DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 180 LABELS unit COST 12)
# LoLA's packets against a second MessagePack implementation (Python's: tests/helpers/lola_check.py).
add_executable(lola_test lola_test.cpp)
target_link_libraries(lola_test PRIVATE fb_lola GTest::gtest_main)
target_compile_definitions(lola_test PRIVATE FB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(lola_test DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60 LABELS unit)
add_executable(codec_test codec_test.cpp)
target_link_libraries(codec_test PRIVATE fb_json GTest::gtest_main)
gtest_discover_tests(codec_test DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60 LABELS unit)

# Helper binaries the tests run (tests/helpers/: none of them is a test).
add_executable(fb-stub-component helpers/stub_component.cpp)
target_link_libraries(fb-stub-component PRIVATE fb_component CLI11::CLI11)
# The link emulator (helpers/netem.cpp): NFQUEUE from libnetfilter_queue (scripts/lib.sh installs it).
find_package(PkgConfig REQUIRED)
pkg_check_modules(NFQ REQUIRED IMPORTED_TARGET libnetfilter_queue)
add_executable(fb-netem helpers/netem.cpp)
target_link_libraries(fb-netem PRIVATE PkgConfig::NFQ CLI11::CLI11)

# The longest tests (seconds, as measured): ctest -j starts them first, so a fresh clone's run
# does not end with one of them alone (ctest keeps measured costs only from a previous run).
set(fb_cost_lola_session_test 60)
set(fb_cost_link_test 25)
set(fb_cost_security_test 12)
function(fb_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE fb_blackboard_test_internals GTest::gtest_main ${ARGN})
  target_compile_definitions(${name} PRIVATE FB_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
                                             FB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(${name} fbd fb-hello fb-bbdemo fb-stub-component fb-launch)
  # Tiers (ctest -L): integration (real fbd and processes), sim (the simulated Nao), and tsan:
  # integration tests of in-process concurrency, run again under ThreadSanitizer. (One label per
  # test: gtest_discover_tests cannot pass a list of labels.)
  set(label integration)
  if(name MATCHES "^(concurrency|blackboard|follower|log)_test$")
    set(label tsan)
  elseif(name MATCHES "^(fbsim|followball|walk_session|lola_session|link)_test$")
    set(label sim)
  endif()
  set(cost 1)
  if(DEFINED fb_cost_${name})
    set(cost ${fb_cost_${name}})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 LABELS ${label} COST ${cost})
endfunction()

fb_test(blackboard_test)
fb_test(multiprocess_test)
fb_test(subscription_test)
fb_test(crash_test)
fb_test(daemon_test)
fb_test(concurrency_test)
fb_test(follower_test)
fb_test(os_test)
fb_test(log_test fb_log)
# The kernel fallbacks (fb/kernel.hpp), forced: the same suites again as on a Nao's 4.4 kernel
# (no futex_waitv, no pidfd_open); fbd and every child they start inherit the variable.
foreach(t blackboard_test subscription_test crash_test daemon_test)
  add_test(NAME Fallback.${t} COMMAND ${t})
  set_tests_properties(Fallback.${t} PROPERTIES ENVIRONMENT FB_KERNEL_FALLBACK=all
                       LABELS integration TIMEOUT 300)
endforeach()
fb_test(readme_test)
fb_test(component_test nlohmann_json::nlohmann_json)
fb_test(component_api_test nlohmann_json::nlohmann_json)
add_dependencies(component_api_test fbctl fb-head)
find_package(nlohmann_json REQUIRED)
fb_test(fbctl_test nlohmann_json::nlohmann_json)
add_dependencies(fbctl_test fbctl)
# Label sim is never run under a sanitizer (scripts/test: -LE sim), so a sanitizer build does not
# build it either: each configuration builds only what it tests.
if(NOT FB_SANITIZE)
  add_executable(sim_test sim_test.cpp)
  target_link_libraries(sim_test PRIVATE fb_sim_world fb_sim_render GTest::gtest_main)
  gtest_discover_tests(sim_test DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 LABELS sim)
endif()
add_executable(frame_test frame_test.cpp)
target_link_libraries(frame_test PRIVATE fb_nao_frame GTest::gtest_main)
gtest_discover_tests(frame_test DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60 LABELS unit)
add_executable(nao_body_test nao_body_test.cpp)
target_link_libraries(nao_body_test PRIVATE fb_sim_world fb_sim_render GTest::gtest_main)
# Label unit (not sim): it runs under ASan too, but for its minute of standing (scripts/test).
gtest_discover_tests(nao_body_test DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 180 LABELS unit)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
if(NOT FB_SANITIZE) # label sim (above)
  fb_test(fbsim_test ${OpenCV_LIBS} fb_nao_io) # imgcodecs: the reference reader of fb-sim's PNG
  add_dependencies(fbsim_test fb-sim fbctl)
endif()
fb_test(camera_test fb_nao_frame)
add_dependencies(camera_test fb-camera)
fb_test(lola_backend_test fb_lola fb_nao_frame fb_launch_file)
add_dependencies(lola_backend_test fb-lola fb-camera fb-walk fb-ballperception fb-head fb-turn
                 fb-gostraight fb-followball)
if(NOT FB_SANITIZE) # label sim (above)
  fb_test(lola_session_test fb_launch_file nlohmann_json::nlohmann_json)
  add_dependencies(lola_session_test fb-sim fb-lola fb-walk fb-eval fb-judge fb-ballperception fb-head
                   fb-turn fb-gostraight fb-followball)
  fb_test(walk_session_test fb_nao_io)
  add_dependencies(walk_session_test fb-sim fb-walk)
  fb_test(followball_test fb_followball fb_launch_file nlohmann_json::nlohmann_json)
  add_dependencies(followball_test fbctl fb-sim fb-ballperception fb-head fb-turn fb-gostraight fb-followball fb-eval
                   fb-judge)
endif()
# fb-eval's library alone: oracle, profiles, report.
if(FB_BUILD_SIM)
  add_executable(eval_test eval_test.cpp)
  target_link_libraries(eval_test PRIVATE fb_eval GTest::gtest_main nlohmann_json::nlohmann_json)
  gtest_discover_tests(eval_test DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 LABELS unit)
endif()
add_executable(ballperception_test ballperception_test.cpp)
target_link_libraries(ballperception_test PRIVATE fb_followball fb_sim_render GTest::gtest_main)
# The dark-hall tests render and search 1,728 noisy frames each: ~2 min under ASan (TIMEOUT, and
# COST so ctest starts them first).
gtest_discover_tests(ballperception_test DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 360 LABELS unit COST 40)
fb_test(video_test fb_sim_render fb_nao_frame)
add_dependencies(video_test fb-video fb-ballperception fb-head)
fb_test(bridge_test fb_dds fb_nao_frame nlohmann_json::nlohmann_json)
add_dependencies(bridge_test fb-bridge fbctl fb-head fb-bad-sample)
# fb-bridge --ros2 against the types idlc compiled from ROS 2's .msg files (daemon/CMakeLists.txt).
fb_test(ros2_test fb_dds fb_ros2_idl ${OpenCV_LIBS})
add_dependencies(ros2_test fb-bridge)
# DDS Security: a team from scripts/dds-security (openssl), the bridge and fbctl with --security.
fb_test(security_test fb_dds)
add_dependencies(security_test fb-bridge fbctl)
# The remote-broker case, over a clean and an impaired link (fb-netem).
if(NOT FB_SANITIZE) # label sim (above)
  fb_test(link_test)
  add_dependencies(link_test fb-bridge fb-netem fb-sim fb-ballperception fb-head fb-turn fb-gostraight
                             fb-followball)
endif()
# A hostile DDS peer: a type named as followball.idl's Command with another layout, without type
# information so Cyclone matches it by name and the bridge's reader cannot deserialise it.
find_package(CycloneDDS REQUIRED)
idlc_generate(TARGET fb_bad_sample_idl FILES helpers/bad_sample.idl NO_TYPE_INFO)
add_executable(fb-bad-sample helpers/bad_sample.cpp)
target_link_libraries(fb-bad-sample PRIVATE fb_bad_sample_idl CycloneDDS::ddsc)
# The bridge's logic on an in-memory transport: no Cyclone linked.
fb_test(bridge_unit_test fb_bridge fb_nao_frame)
fb_test(faults_test)
add_dependencies(faults_test fbctl fb-sim fb-gostraight fb-head)
if(NOT FB_SANITIZE) # label sim (above)
  add_executable(determinism_test determinism_test.cpp)
  target_link_libraries(determinism_test PRIVATE fb_blackboard GTest::gtest_main nlohmann_json::nlohmann_json)
  target_compile_definitions(determinism_test PRIVATE FB_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  add_dependencies(determinism_test fb-eval fb-judge fb-launch fbd fb-sim fb-ballperception fb-head fb-turn
                   fb-gostraight fb-followball)
  # RUN_SERIAL: its CPU hogs must not slow the tests that run beside it.
  gtest_discover_tests(determinism_test DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 900 LABELS sim RUN_SERIAL TRUE)
endif()
# Recording: the reference MCAP reader (@mcap/core, Foxglove's) from npm, installed into the build
# folder once per build (the fixture), pinned by tests/helpers/npm/package-lock.json, with the
# scripts that use it (an .mjs finds its packages from its own folder up).
find_program(NPM npm)
add_test(NAME Npm.InstallReferenceClients
         COMMAND sh -c "mkdir -p npm && cp ${CMAKE_CURRENT_SOURCE_DIR}/helpers/npm/package.json ${CMAKE_CURRENT_SOURCE_DIR}/helpers/npm/package-lock.json ${CMAKE_CURRENT_SOURCE_DIR}/helpers/*.mjs npm/ && cd npm && ${NPM} ci --no-audit --no-fund --ignore-scripts --loglevel=error"
         WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(Npm.InstallReferenceClients PROPERTIES FIXTURES_SETUP npm LABELS integration
                     TIMEOUT 300)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
add_executable(record_test record_test.cpp)
target_link_libraries(record_test PRIVATE fb_record fb_launch_file GTest::gtest_main nlohmann_json::nlohmann_json
                                          ${OpenCV_LIBS})
target_compile_definitions(record_test PRIVATE FB_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
                                               FB_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                               FB_NPM_DIR="${CMAKE_BINARY_DIR}/npm")
add_dependencies(record_test fbd fbctl fb-record fb-replay fb-sim fb-launch fb-ballperception fb-head fb-turn
                 fb-gostraight fb-followball)
gtest_discover_tests(record_test DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 LABELS integration
                     FIXTURES_REQUIRED npm)
# The live monitor: its page in headless Chromium (puppeteer-core) and its Foxglove endpoint
# through @foxglove/ws-protocol, both from the npm fixture.
find_program(NODE node REQUIRED)
add_executable(web_test web_test.cpp)
target_link_libraries(web_test PRIVATE fb_blackboard fb_launch_file GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(web_test PRIVATE FB_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
                                            FB_BUILD_DIR="${CMAKE_BINARY_DIR}" FB_NODE="${NODE}"
                                            FB_NPM_DIR="${CMAKE_BINARY_DIR}/npm")
add_dependencies(web_test fbd fbctl fb-web fb-stub-component fb-sim fb-launch fb-ballperception fb-head fb-turn
                 fb-gostraight fb-followball)
gtest_discover_tests(web_test DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 180 LABELS integration
                     FIXTURES_REQUIRED npm)
fb_test(hardening_test nlohmann_json::nlohmann_json)
fb_test(guard_test fb_nao_io)
add_dependencies(guard_test fbctl)
add_dependencies(hardening_test fbctl fb-imgdump fb-ballperception fb-launch)

# A third-party client of fb-bridge on eProsima Fast DDS 2.9, its types generated by fastddsgen
# 2.3 from the IDL unchanged (Debian's libfastrtps-dev, fastddsgen). Built without sanitizers:
# Fast DDS itself is not instrumented.
option(FB_FASTDDS_CLIENT "the Fast DDS client bridge_test runs (when Fast DDS is installed)" ON)
find_package(fastrtps QUIET)
find_program(FASTDDSGEN fastddsgen)
if(FB_FASTDDS_CLIENT AND fastrtps_FOUND AND FASTDDSGEN)
  set(gen ${CMAKE_CURRENT_BINARY_DIR}/fastdds_gen)
  set(idl ${CMAKE_SOURCE_DIR}/daemon/bridge/followball.idl)
  add_custom_command(
    OUTPUT ${gen}/followball.cxx ${gen}/followballPubSubTypes.cxx
    COMMAND ${CMAKE_COMMAND} -E make_directory ${gen}
    COMMAND ${FASTDDSGEN} -replace -d ${gen} ${idl} > ${gen}/fastddsgen.log 2>&1
    DEPENDS ${idl} COMMENT "fastddsgen followball.idl")
  add_executable(fb-fastdds-client helpers/fastdds_client.cpp ${gen}/followball.cxx ${gen}/followballPubSubTypes.cxx)
  target_include_directories(fb-fastdds-client PRIVATE ${gen})
  target_compile_options(fb-fastdds-client PRIVATE -fno-sanitize=all -w)
  target_link_options(fb-fastdds-client PRIVATE -fno-sanitize=all)
  target_link_libraries(fb-fastdds-client PRIVATE fastrtps fastcdr)
  foreach(t bridge_test security_test)
    add_dependencies(${t} fb-fastdds-client)
    target_compile_definitions(${t} PRIVATE FB_HAVE_FASTDDS=1)
  endforeach()
endif()

# A component's declarations checked by the compiler (GCC: clang 14 does not evaluate consteval
# constructors in member initialisers, and leaves these to the registration's check): the probe
# compiles as it is, and each broken variant fails with the rule it breaks in the message.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_library(contract_probe OBJECT helpers/contract_probe.cpp)
  target_link_libraries(contract_probe PRIVATE fb_component)
  foreach(v BAD_NAME BAD_DEFAULT BAD_RANGE)
    string(TOLOWER ${v} lv)
    add_library(contract_probe_${lv} OBJECT EXCLUDE_FROM_ALL helpers/contract_probe.cpp)
    target_link_libraries(contract_probe_${lv} PRIVATE fb_component)
    target_compile_definitions(contract_probe_${lv} PRIVATE FB_PROBE_${v})
  endforeach()
  add_test(NAME Contract.AMisspeltNameFailsTheBuild
           COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target contract_probe_bad_name)
  add_test(NAME Contract.ADefaultOutsideItsRangeFailsTheBuild
           COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target contract_probe_bad_default)
  add_test(NAME Contract.ARangeUpsideDownFailsTheBuild
           COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target contract_probe_bad_range)
  set_tests_properties(Contract.AMisspeltNameFailsTheBuild PROPERTIES
                       PASS_REGULAR_EXPRESSION "a_name_is_1_to_63_chars_of_letters_digits")
  set_tests_properties(Contract.ADefaultOutsideItsRangeFailsTheBuild
                       Contract.ARangeUpsideDownFailsTheBuild PROPERTIES
                       PASS_REGULAR_EXPRESSION "a_default_lies_within_its_range")
  set_tests_properties(Contract.AMisspeltNameFailsTheBuild Contract.ADefaultOutsideItsRangeFailsTheBuild
                       Contract.ARangeUpsideDownFailsTheBuild PROPERTIES
                       RESOURCE_LOCK build TIMEOUT 300)
endif()

# The SDK: install this build into a temporary prefix, build examples/component_template against
# it, run it (tests/helpers/sdk_template_test.sh). Not under sanitizers: the template is built
# without them and cannot link instrumented libraries.
if(NOT FB_SANITIZE)
  add_test(NAME Sdk.TemplateBuildsAgainstTheInstallAndRuns
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/helpers/sdk_template_test.sh ${CMAKE_BINARY_DIR}
                   ${CMAKE_SOURCE_DIR})
  set_tests_properties(Sdk.TemplateBuildsAgainstTheInstallAndRuns PROPERTIES LABELS integration
                       TIMEOUT 300 COST 14)
endif()

# [daily-use] 1: the install runs the demo by name from any folder (tests/helpers/install_demo_test.sh).
if(NOT FB_SANITIZE AND FB_BUILD_SIM)
  add_test(NAME Install.TheDemoRunsFromThePrefixByNameAnywhere
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/helpers/install_demo_test.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(Install.TheDemoRunsFromThePrefixByNameAnywhere PROPERTIES
                       LABELS integration TIMEOUT 120)
endif()

# The Python package (python/): pytest against real fbds, one ctest per file. No bytecode or
# pytest cache is written into the source tree.
if(TARGET _followball)
  foreach(t blackboard components nao session readme)
    add_test(NAME Python.${t}
             COMMAND ${FB_PYTHON} -m pytest -q -p no:cacheprovider
                     ${CMAKE_CURRENT_SOURCE_DIR}/python/test_${t}.py)
    set_tests_properties(Python.${t} PROPERTIES TIMEOUT 300 ENVIRONMENT
      "PYTHONPATH=${CMAKE_BINARY_DIR}/python;FB_BUILD_DIR=${CMAKE_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1")
  endforeach()
endif()

# [lola] 5: the robot's bundle (scripts/robot-bundle) runs in an empty root with the old kernel's
# fallbacks (scripts/robot-check). Not in sanitizer builds: their runtime is not the robot's.
if(NOT FB_SANITIZE)
  add_test(NAME RobotBuild.TheBundleRunsInAnEmptyRootWithTheOldKernelsFallbacks
           COMMAND sh -c "rm -rf \"$1\" && ${CMAKE_SOURCE_DIR}/scripts/robot-bundle ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} \"$1\" && ${CMAKE_SOURCE_DIR}/scripts/robot-check \"$1\"; rc=$?; rm -rf \"$1\"; exit $rc"
                   robot-check ${CMAKE_BINARY_DIR}/robot-bundle-test)
  set_tests_properties(RobotBuild.TheBundleRunsInAnEmptyRootWithTheOldKernelsFallbacks PROPERTIES
                       SKIP_RETURN_CODE 77 TIMEOUT 120 LABELS integration)
endif()
