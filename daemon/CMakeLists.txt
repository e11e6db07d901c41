add_executable(fbd fbd.cpp)
target_link_libraries(fbd PRIVATE fb_blackboard_internal CLI11::CLI11)
