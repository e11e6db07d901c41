add_executable(fbd fbd.cpp)
target_link_libraries(fbd PRIVATE fb_blackboard fb_log CLI11::CLI11)

if(NOT FB_BUILD_BRIDGE)
  return()
endif()
# fb-bridge and fb_dds (shared with fbctl --remote): the blackboard on Cyclone DDS.
find_package(CycloneDDS REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
idlc_generate(TARGET fb_dds_idl FILES bridge/followball.idl)
file(READ bridge/loopback.xml FB_LOOPBACK_XML)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/loopback_config.cpp.in
     "namespace fb::dds { extern const char *const kLoopbackConfig = R\"fbxml(@FB_LOOPBACK_XML@)fbxml\"; }\n")
configure_file(${CMAKE_CURRENT_BINARY_DIR}/loopback_config.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/loopback_config.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS bridge/loopback.xml)
add_library(fb_dds STATIC bridge/dds_link.cpp ${CMAKE_CURRENT_BINARY_DIR}/loopback_config.cpp)
target_include_directories(fb_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/bridge)
target_link_libraries(fb_dds PUBLIC fb_dds_idl CycloneDDS::ddsc fb_blackboard)
# Cyclone's DDS Security plugins (--security): Debian keeps them beside libddsc, not on the
# loader's path, so their folder is compiled in (empty: --security says they are missing).
find_file(FB_DDS_SECURITY_AUTH libdds_security_auth.so
          PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/libddsc0debian /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}
                /usr/local/lib /usr/lib NO_DEFAULT_PATH)
set(FB_DDS_SECURITY_DIR "")
if(FB_DDS_SECURITY_AUTH)
  get_filename_component(FB_DDS_SECURITY_DIR ${FB_DDS_SECURITY_AUTH} DIRECTORY)
endif()
target_compile_definitions(fb_dds PRIVATE FB_DDS_SECURITY_DIR="${FB_DDS_SECURITY_DIR}")
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
target_link_libraries(fb_dds PRIVATE OpenSSL::Crypto)
set_target_properties(fb_dds PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The bridge's logic over the Transport seam (bridge/transport.hpp): no Cyclone here, so its unit
# tests run on an in-memory transport. blob_in is what comes in as blobs (a fuzzer drives it too).
add_library(fb_blob_in STATIC bridge/blob_in.cpp)
target_include_directories(fb_blob_in PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/bridge ${OpenCV_INCLUDE_DIRS})
target_link_libraries(fb_blob_in PUBLIC fb_blackboard ${OpenCV_LIBS})
add_library(fb_bridge STATIC bridge/bridge.cpp bridge/outbound.cpp bridge/images.cpp
                             bridge/inbound.cpp bridge/commands.cpp bridge/peers.cpp)
target_include_directories(fb_bridge PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/bridge)
target_link_libraries(fb_bridge PUBLIC fb_blob_in fb_blackboard PRIVATE fb_log fb_nao_frame ${OpenCV_LIBS})
# The real transport: Cyclone DDS.
# --ros2: ROS 2's own .msg files (bridge/ros2/interfaces/, verbatim) to the IDL rosidl makes for
# DDS (bridge/ros2/msg2idl.py), compiled by idlc; the bridge's test reads it the same way.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
file(GLOB_RECURSE FB_ROS2_MSGS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/bridge/ros2/interfaces
     ${CMAKE_CURRENT_SOURCE_DIR}/bridge/ros2/interfaces/*.msg)
list(SORT FB_ROS2_MSGS)
set(FB_ROS2_IDL ${CMAKE_CURRENT_BINARY_DIR}/ros2_interfaces.idl)
execute_process(COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/bridge/ros2/msg2idl.py
                        ${FB_ROS2_IDL} ${CMAKE_CURRENT_SOURCE_DIR}/bridge/ros2/interfaces ${FB_ROS2_MSGS}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "msg2idl.py failed")
endif()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS bridge/ros2/msg2idl.py)
idlc_generate(TARGET fb_ros2_idl FILES ${FB_ROS2_IDL} DEFAULT_EXTENSIBILITY final)
add_library(fb_bridge_cyclone STATIC bridge/cyclone_transport.cpp bridge/ros2.cpp)
target_link_libraries(fb_bridge_cyclone PUBLIC fb_bridge fb_dds fb_ros2_idl)
add_executable(fb-bridge bridge/fb_bridge.cpp)
target_link_libraries(fb-bridge PRIVATE fb_bridge_cyclone fb_log CLI11::CLI11)
