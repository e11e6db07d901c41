# A component of your own, built against an installed followball:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/where/followball/is && cmake --build build
cmake_minimum_required(VERSION 3.20)
project(my_component LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(followball CONFIG REQUIRED)
add_executable(fb-counter counter.cpp)
target_link_libraries(fb-counter PRIVATE followball::component)
