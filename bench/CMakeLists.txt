find_package(nlohmann_json REQUIRED)
add_executable(fb-bench fb_bench.cpp common.cpp blackboard_cases.cpp system_cases.cpp bridge_cases.cpp
                        peers.cpp kernel_cases.cpp record_cases.cpp web_cases.cpp
                        latency_cases.cpp)
target_link_libraries(fb-bench PRIVATE fb_blackboard fb_followball fb_walk fb_sim_render fb_record fb_launch_file CLI11::CLI11
                                       nlohmann_json::nlohmann_json)
target_compile_definitions(fb-bench PRIVATE FB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
if(TARGET _followball) # the Python rows (bench/python_cases.cpp)
  target_sources(fb-bench PRIVATE python_cases.cpp)
  target_compile_definitions(fb-bench PRIVATE FB_PYTHON="${FB_PYTHON}"
                                              FB_PYTHON_DIR="${CMAKE_BINARY_DIR}/python")
  add_dependencies(fb-bench _followball)
endif()
add_executable(fb-bench-waitset-echo peers/waitset_echo.cpp)
target_link_libraries(fb-bench-waitset-echo PRIVATE fb_blackboard)
add_dependencies(fb-bench fbd fb-stub-component fb-sim fb-bridge fb-eval fb-bench-waitset-echo fb-record
                 fb-web fb-launch fb-ballperception fb-head fb-turn fb-gostraight fb-followball)
if(TARGET fb-netem) # the impaired-link rows (tests/helpers/netem.cpp)
  add_dependencies(fb-bench fb-netem)
endif()
# Keeps the benchmark building and running; its figures are never a pass condition.
add_test(NAME bench_quick COMMAND fb-bench --quick)
set_tests_properties(bench_quick PROPERTIES TIMEOUT 300 LABELS bench COST 35) # first: the longest

# Peers, built when their Debian packages are there (scripts/ install them).
find_package(iceoryx_posh CONFIG QUIET)
if(iceoryx_posh_FOUND)
  add_executable(fb-bench-iceoryx peers/iceoryx_pp.cpp)
  target_link_libraries(fb-bench-iceoryx PRIVATE iceoryx_posh::iceoryx_posh)
  add_dependencies(fb-bench fb-bench-iceoryx)
endif()
find_package(CycloneDDS CONFIG QUIET)
if(CycloneDDS_FOUND)
  idlc_generate(TARGET fb_bench_pingpong_idl FILES peers/PingPong.idl)
  add_executable(fb-bench-cyclonedds peers/cyclone_pp.c)
  target_link_libraries(fb-bench-cyclonedds PRIVATE fb_bench_pingpong_idl CycloneDDS::ddsc)
  add_dependencies(fb-bench fb-bench-cyclonedds)
endif()
