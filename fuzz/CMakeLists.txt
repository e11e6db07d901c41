# libFuzzer targets (clang: -DFB_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++), built from the parsers'
# own sources so this configuration needs neither Simbody nor Cyclone. Each runs briefly in the
# suite from its checked-in seed corpus (new inputs go to a scratch directory, never into it);
# scripts/fuzz runs them for longer.
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
set(src ${CMAKE_SOURCE_DIR})
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(ZLIB REQUIRED IMPORTED_TARGET zlib)

add_library(fuzz_parsers STATIC ${src}/components/launch/launch_file.cpp ${src}/simbody_sim/scenario.cpp
                                ${src}/cli/snapshot.cpp ${src}/daemon/bridge/blob_in.cpp
                                ${src}/record/src/mcap_reader.cpp ${src}/record/src/mcap_writer.cpp)
target_include_directories(fuzz_parsers PUBLIC ${src}/components/launch ${src}/simbody_sim ${src}/cli ${src}/nao_io/include
                                               ${src}/daemon/bridge ${src}/record/include
                                               ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(fuzz_parsers PRIVATE FB_SHARE_FROM_BIN="${FB_SHARE_FROM_BIN}")
target_link_libraries(fuzz_parsers PUBLIC fb_blackboard_test_internals fb_json tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json
                                          ${OpenCV_LIBS} PkgConfig::ZSTD PkgConfig::LZ4 PkgConfig::ZLIB)

# fb-web's sessions and steering, over the hub (its threads included: they run as in fb-web).
add_library(fuzz_web_sessions STATIC ${src}/web/src/hub.cpp ${src}/web/src/components.cpp
                                     ${src}/web/src/steer.cpp ${src}/web/src/page.cpp
                                     ${src}/web/src/foxglove.cpp ${src}/record/src/messages.cpp
                                     ${src}/nao_io/src/frame.cpp)
target_include_directories(fuzz_web_sessions PUBLIC ${src}/web/src ${src}/web/include
                                                    ${src}/nao_io/include)
target_link_libraries(fuzz_web_sessions PUBLIC fuzz_parsers Threads::Threads)

# LoLA's packets (nao_io/src/lola.cpp on msgpack-c).
find_package(msgpack CONFIG REQUIRED PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/msgpackc-cxx
             NO_DEFAULT_PATH)
add_library(fuzz_lola_codec STATIC ${src}/nao_io/src/lola.cpp)
target_include_directories(fuzz_lola_codec PUBLIC ${src}/nao_io/include)
target_link_libraries(fuzz_lola_codec PUBLIC fb_blackboard_test_internals PRIVATE msgpackc-cxx)
target_compile_definitions(fuzz_lola_codec PRIVATE MSGPACK_NO_BOOST)

foreach(name launch scenario segment load blob mcap web lola)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE fuzz_parsers)
  if(name STREQUAL "web")
    target_link_libraries(fuzz_${name} PRIVATE fuzz_web_sessions)
  endif()
  if(name STREQUAL "lola")
    target_link_libraries(fuzz_${name} PRIVATE fuzz_lola_codec)
  endif()
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set(scratch ${CMAKE_BINARY_DIR}/fuzz-scratch/${name})
  add_test(NAME fuzz_${name}
           COMMAND sh -c "rm -rf ${scratch} && mkdir -p ${scratch} && exec $<TARGET_FILE:fuzz_${name}> -max_total_time=8 -timeout=10 -rss_limit_mb=4096 -print_final_stats=1 ${scratch} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}")
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz TIMEOUT 120)
endforeach()
