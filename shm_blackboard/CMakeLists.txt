add_library(fb_blackboard
  src/futex.cpp src/segment.cpp src/types.cpp src/blackboard.cpp src/var_access.cpp
  src/blob.cpp src/subscription.cpp src/reclaim.cpp src/activation.cpp src/waitset.cpp src/liveness.cpp)
add_library(fb::blackboard ALIAS fb_blackboard)
target_include_directories(fb_blackboard PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(fb_blackboard PUBLIC Threads::Threads)
set_target_properties(fb_blackboard PROPERTIES POSITION_INDEPENDENT_CODE ON)

# fbd and white-box tests reach the segment internals (reclaim, sweep, the test hook).
add_library(fb_blackboard_internal INTERFACE)
target_include_directories(fb_blackboard_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(fb_blackboard_internal INTERFACE fb_blackboard)

add_executable(fb-hello examples/hello_blackboard.cpp)
target_link_libraries(fb-hello PRIVATE fb_blackboard)
add_executable(fb-bbdemo examples/bbdemo.cpp)
target_link_libraries(fb-bbdemo PRIVATE fb_blackboard)
