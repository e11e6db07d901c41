# Recording: fb_mcap (the MCAP format: writer, reader, recovery; zstd and lz4), fb_record (a
# blackboard to MCAP and back), and the tools fb-record and fb-replay.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(ZLIB REQUIRED IMPORTED_TARGET zlib)
add_library(fb_mcap STATIC src/mcap_writer.cpp src/mcap_reader.cpp)
target_include_directories(fb_mcap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(fb_mcap PUBLIC fb_blackboard PRIVATE PkgConfig::ZSTD PkgConfig::LZ4 PkgConfig::ZLIB)

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json REQUIRED)
add_library(fb_record STATIC src/recorder.cpp src/messages.cpp src/info.cpp src/replay.cpp)
target_link_libraries(fb_record PUBLIC fb_mcap fb_blackboard PRIVATE fb_json fb_nao_frame ${OpenCV_LIBS}
                                                                   nlohmann_json::nlohmann_json)
add_executable(fb-record fb_record.cpp record_cli.cpp)
target_link_libraries(fb-record PRIVATE fb_record fb_log CLI11::CLI11)
add_executable(fb-replay fb_replay.cpp)
target_link_libraries(fb-replay PRIVATE fb_record fb_log CLI11::CLI11)
