add_library(fb_blackboard
  src/futex.cpp src/segment.cpp src/types.cpp src/blackboard.cpp src/var_access.cpp
  src/blob.cpp src/subscription.cpp src/reclaim.cpp src/activation.cpp src/registration.cpp src/waitset.cpp src/liveness.cpp src/kernel.cpp
  src/daemon.cpp src/encoded_image.cpp src/follower.cpp src/os.cpp src/log_ring.cpp)
add_library(fb::blackboard ALIAS fb_blackboard)
target_include_directories(fb_blackboard PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
set_target_properties(fb_blackboard PROPERTIES EXPORT_NAME blackboard)
target_link_libraries(fb_blackboard PUBLIC Threads::Threads)
set_target_properties(fb_blackboard PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Test-only: white-box tests and fuzzers reach the segment's internals (layout, reclaim, sweep,
# the test hook). Nothing else may link it: every program uses the public include/fb/ only
# (tests/layering_test checks the link graph).
add_library(fb_blackboard_test_internals INTERFACE)
target_include_directories(fb_blackboard_test_internals INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(fb_blackboard_test_internals INTERFACE fb_blackboard)

add_executable(fb-hello examples/hello_blackboard.cpp)
target_link_libraries(fb-hello PRIVATE fb_blackboard)
add_executable(fb-bbdemo examples/bbdemo.cpp)
target_link_libraries(fb-bbdemo PRIVATE fb_blackboard)

# fb_json (codec/): the tools' one JSON codec (values, components, a dump that never throws).
# Not part of the core's data path, nor of the SDK: the core stays plain C++.
find_package(nlohmann_json REQUIRED)
add_library(fb_json STATIC codec/json.cpp)
target_include_directories(fb_json PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/codec/include)
target_link_libraries(fb_json PUBLIC fb_blackboard nlohmann_json::nlohmann_json)

# fb_log (log/): logging for components and tools (levels, fmt formatting, the rate limit; stderr
# and the blackboard's log ring). Beside the core, not in it: the core links no package.
find_package(fmt REQUIRED)
add_library(fb_log STATIC log/logging.cpp)
target_include_directories(fb_log PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/log/include>
                                         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(fb_log PUBLIC fb_blackboard fmt::fmt)
set_target_properties(fb_log PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME log)
