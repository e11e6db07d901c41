# fb_nao_io: the robot's I/O contract (variable names, units, joint limits) and camera geometry.
find_package(Eigen3 REQUIRED)
add_library(fb_nao_io INTERFACE)
target_include_directories(fb_nao_io INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                               $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(fb_nao_io PROPERTIES EXPORT_NAME nao_io)
target_link_libraries(fb_nao_io INTERFACE Eigen3::Eigen)

# fb_nao_frame: the camera backends' frame conversion (OpenCV).
find_package(OpenCV REQUIRED COMPONENTS core imgproc videoio)
add_library(fb_nao_frame STATIC src/frame.cpp)
target_include_directories(fb_nao_frame PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(fb_nao_frame PUBLIC fb_nao_io fb_blackboard ${OpenCV_LIBS})

# fb-video: the `video` backend (camera from a file or /dev/videoN; motion commands recorded).
add_library(fb_video_session STATIC video/video_session.cpp)
target_include_directories(fb_video_session PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/video)
target_link_libraries(fb_video_session PUBLIC fb_nao_frame fb_blackboard)
add_executable(fb-video video/fb_video.cpp)
target_link_libraries(fb-video PRIVATE fb_video_session fb_log CLI11::CLI11)

# fb_lola: LoLA's packet layer (fb/nao/lola.hpp): MessagePack through msgpack-c (header-only,
# libmsgpack-cxx-dev), no Boost.
find_package(msgpack CONFIG REQUIRED PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/msgpackc-cxx NO_DEFAULT_PATH)
add_library(fb_lola STATIC src/lola.cpp src/lola_socket.cpp)
target_link_libraries(fb_lola PUBLIC fb_nao_io fb_blackboard PRIVATE msgpackc-cxx)
target_compile_definitions(fb_lola PRIVATE MSGPACK_NO_BOOST)

# fb-lola: the robot's body through LoLA (lola/: the cycle's rules, the socket loop, a thin main).
add_library(fb_lola_backend STATIC lola/backend.cpp lola/client.cpp)
target_include_directories(fb_lola_backend PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lola)
target_link_libraries(fb_lola_backend PUBLIC fb_lola fb_blackboard)
add_executable(fb-lola lola/fb_lola.cpp)
target_link_libraries(fb-lola PRIVATE fb_lola_backend fb_log CLI11::CLI11)

# fb-camera: the robot's cameras through V4L2 (camera/: the sources, the backend, a thin main).
add_library(fb_camera_backend STATIC camera/camera_backend.cpp camera/v4l2_source.cpp
                                     camera/file_source.cpp)
target_include_directories(fb_camera_backend PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/camera)
target_link_libraries(fb_camera_backend PUBLIC fb_nao_frame fb_blackboard)
add_executable(fb-camera camera/fb_camera.cpp)
target_link_libraries(fb-camera PRIVATE fb_camera_backend fb_log CLI11::CLI11)
