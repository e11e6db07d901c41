# fb_nao_io: the robot's I/O contract (variable names, units, joint limits) and camera geometry.
find_package(Eigen3 REQUIRED)
add_library(fb_nao_io INTERFACE)
target_include_directories(fb_nao_io INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(fb_nao_io INTERFACE Eigen3::Eigen)
