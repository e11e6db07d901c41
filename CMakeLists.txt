cmake_minimum_required(VERSION 3.20)
project(followball VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(FB_SANITIZE "address,undefined | thread | empty" "")
if(FB_SANITIZE)
  add_compile_options(-fsanitize=${FB_SANITIZE} -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${FB_SANITIZE})
endif()
# -Wno-restrict: GCC 12 false positive in std::string (GCC bug 105329).
add_compile_options(-Wall -Wextra -Wno-missing-field-initializers -Wno-restrict)

find_package(Threads REQUIRED)

# The fuzzing configuration builds the library and its fuzz targets only (fuzz/CMakeLists.txt).
option(FB_FUZZ "libFuzzer targets only (needs clang)" OFF)
if(FB_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
  enable_testing()
  add_subdirectory(shm_blackboard)
  add_subdirectory(fuzz)
  return()
endif()

find_package(CLI11 REQUIRED)

enable_testing()

add_subdirectory(shm_blackboard)
add_subdirectory(daemon)
add_subdirectory(nao_io)
add_subdirectory(components)
add_subdirectory(cli)
add_subdirectory(simbody_sim)
add_subdirectory(tests)
add_subdirectory(bench)
