find_package(Simbody REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZLIB REQUIRED IMPORTED_TARGET zlib)

# Simbody 3.7's headers do not compile as C++20 with g++ 12, and Debian built it without NDEBUG
# (some inline classes change layout under NDEBUG: Release builds would segfault in
# realizeTopology()). So the one file that includes Simbody is C++17 with -UNDEBUG.
add_library(fb_sim_world STATIC world.cpp nao_world.cpp nao_parts.cpp)
set_target_properties(fb_sim_world PROPERTIES CXX_STANDARD 17 POSITION_INDEPENDENT_CODE ON)
target_compile_options(fb_sim_world PRIVATE -UNDEBUG -Wno-array-bounds)
target_include_directories(fb_sim_world PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fb_sim_world PUBLIC fb_nao_io PRIVATE ${Simbody_LIBRARIES})

add_library(fb_sim_render STATIC render.cpp)
target_include_directories(fb_sim_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(fb_sim_render PUBLIC fb_nao_io ${OpenCV_LIBS})

find_package(tomlplusplus REQUIRED)
add_library(fb_sim_scenario STATIC scenario.cpp)
target_include_directories(fb_sim_scenario PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# The core for its Result alone: errors are values here too.
target_link_libraries(fb_sim_scenario PUBLIC fb_blackboard fb_nao_io tomlplusplus::tomlplusplus)
# A session: the simulated Nao on a blackboard (the robot backend fb-sim runs).
add_library(fb_sim_session STATIC session.cpp robot.cpp lola_server.cpp trajectory.cpp png.cpp)
target_link_libraries(fb_sim_session PUBLIC fb_sim_world fb_sim_render fb_sim_scenario fb_nao_frame
                                            fb_lola fb_blackboard PRIVATE PkgConfig::ZLIB)
add_executable(fb-sim fb_sim.cpp)
target_link_libraries(fb-sim PRIVATE fb_sim_session fb_log CLI11::CLI11)
