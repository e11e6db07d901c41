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
  # No -g here: the build type's flags say how much debug information (scripts/test: line tables).
  add_compile_options(-fsanitize=${FB_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${FB_SANITIZE})
endif()
# -Wno-restrict: GCC 12 false positive in std::string (GCC bug 105329).
add_compile_options(-Wall -Wextra -Wno-missing-field-initializers -Wno-restrict)

find_package(Threads REQUIRED)
include(GNUInstallDirs)
# From the programs' folder to the share folder (launch files, examples: cmake/CMakeLists.txt).
file(RELATIVE_PATH FB_SHARE_FROM_BIN "/p/${CMAKE_INSTALL_BINDIR}"
     "/p/${CMAKE_INSTALL_DATADIR}/followball")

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

# What to build: a robot needs neither the simulator nor the benchmark, a component author none
# of them (the installed SDK, cmake/).
option(FB_BUILD_SIM "fb-sim, the Simbody Nao" ON)
option(FB_BUILD_BRIDGE "fb-bridge and fbctl --remote (Cyclone DDS)" ON)
option(FB_BUILD_BENCH "the benchmarks (needs the simulator and the bridge)" ON)
option(FB_BUILD_TESTS "the test suite (needs the simulator and the bridge)" ON)
if((FB_BUILD_TESTS OR FB_BUILD_BENCH) AND NOT (FB_BUILD_SIM AND FB_BUILD_BRIDGE))
  message(FATAL_ERROR "FB_BUILD_TESTS and FB_BUILD_BENCH need FB_BUILD_SIM and FB_BUILD_BRIDGE "
                      "(or turn them off: -DFB_BUILD_TESTS=OFF -DFB_BUILD_BENCH=OFF)")
endif()

enable_testing()

add_subdirectory(shm_blackboard)
add_subdirectory(daemon)
add_subdirectory(nao_io)
add_subdirectory(components)
add_subdirectory(cli)
add_subdirectory(record)
add_subdirectory(web)
# The Python package (pybind11). Not in sanitizer builds: the interpreter is not instrumented.
option(FB_BUILD_PYTHON "the followball Python package (pybind11)" ON)
if(FB_BUILD_PYTHON AND NOT FB_SANITIZE)
  add_subdirectory(python)
endif()
if(FB_BUILD_SIM)
  add_subdirectory(simbody_sim)
endif()
if(FB_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(FB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
add_subdirectory(cmake)

# At -O1 in Release: the tools' mains and command lines. CLI11 is header-only and most of these
# files' compile time at -O3 (fbd.cpp 12.9 s at -O3, 6.4 at -O0), and none of their run time:
# they parse arguments once and call into the libraries, which stay at -O3. (tests/ does the same
# for the tests' own code.)
set(fb_cli_sources daemon/fbd.cpp daemon/bridge/fb_bridge.cpp cli/fbctl.cpp cli/fbctl_cli.cpp
    web/fb_web.cpp record/fb_record.cpp record/fb_replay.cpp record/record_cli.cpp
    nao_io/lola/fb_lola.cpp nao_io/camera/fb_camera.cpp nao_io/video/fb_video.cpp
    components/eval/fb_eval.cpp components/launch/fb_launch.cpp simbody_sim/fb_sim.cpp)
foreach(f ${fb_cli_sources})
  get_filename_component(d ${CMAKE_SOURCE_DIR}/${f} DIRECTORY)
  string(REGEX REPLACE "/(bridge|lola|camera|video|eval|launch)$" "" d ${d})
  if(EXISTS ${CMAKE_SOURCE_DIR}/${f})
    set_source_files_properties(${f} DIRECTORY ${d} PROPERTIES COMPILE_OPTIONS
                                $<$<CONFIG:Release>:-O1>)
  endif()
endforeach()

# The link graph of our targets (build/link_graph.txt: TARGET SOURCE_DIR DEP...), checked against
# the layers of ARCHITECTURE.md by scripts/check-layers (ctest: Layering.Links).
function(fb_collect_targets dir out)
  get_property(ts DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  get_property(subs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(s ${subs})
    fb_collect_targets(${s} more)
    list(APPEND ts ${more})
  endforeach()
  set(${out} ${ts} PARENT_SCOPE)
endfunction()
fb_collect_targets(${CMAKE_SOURCE_DIR} fb_targets)
set(fb_graph "")
foreach(t ${fb_targets})
  get_target_property(type ${t} TYPE)
  if(type STREQUAL "UTILITY")
    continue()
  endif()
  get_target_property(sdir ${t} SOURCE_DIR)
  file(RELATIVE_PATH rel ${CMAKE_SOURCE_DIR} ${sdir})
  set(deps "")
  foreach(p LINK_LIBRARIES INTERFACE_LINK_LIBRARIES)
    get_target_property(l ${t} ${p})
    if(l)
      list(APPEND deps ${l})
    endif()
  endforeach()
  list(REMOVE_DUPLICATES deps)
  list(JOIN deps " " deps)
  string(APPEND fb_graph "${t} ${type} ${rel} ${deps}\n")
endforeach()
file(WRITE ${CMAKE_BINARY_DIR}/link_graph.txt "${fb_graph}")
add_test(NAME Layering.Links COMMAND python3 ${CMAKE_SOURCE_DIR}/scripts/check-layers
                                     ${CMAKE_BINARY_DIR}/link_graph.txt)
add_test(NAME Layering.CheckerCatchesViolations
         COMMAND python3 ${CMAKE_SOURCE_DIR}/scripts/check-layers --self-test)
set_tests_properties(Layering.Links Layering.CheckerCatchesViolations PROPERTIES LABELS unit)
