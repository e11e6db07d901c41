find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(fb-test-component test_component.cpp)
target_link_libraries(fb-test-component PRIVATE fb_component)

function(fb_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE fb_blackboard_internal GTest::gtest_main ${ARGN})
  target_compile_definitions(${name} PRIVATE FB_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
                                             FB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(${name} fbd fb-hello fb-bbdemo fb-test-component fb-launch)
  # Label "tsan": in-process concurrency, run again under ThreadSanitizer.
  set(label multiprocess)
  if(name STREQUAL "concurrency_test" OR name STREQUAL "blackboard_test")
    set(label tsan)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 LABELS ${label})
endfunction()

fb_test(blackboard_test)
fb_test(multiprocess_test)
fb_test(subscription_test)
fb_test(crash_test)
fb_test(daemon_test)
fb_test(concurrency_test)
fb_test(readme_test)
fb_test(component_test)
