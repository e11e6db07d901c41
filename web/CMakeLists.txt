# The live monitor: fb_web (hub, page and Foxglove sessions, steering; websocketpp in
# ws_server.cpp alone, built as C++17 because websocketpp 0.8 is not C++20) and fb-web.
find_package(nlohmann_json REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
foreach(asset index.html:kIndexHtml app.js:kAppJs)
  string(REPLACE ":" ";" parts ${asset})
  list(GET parts 0 file)
  list(GET parts 1 var)
  string(REPLACE "." "_" stem ${file})
  add_custom_command(
    OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/page_${stem}.cpp
    COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/page/${file}
            -DOUT=${CMAKE_CURRENT_BINARY_DIR}/page_${stem}.cpp -DVAR=${var}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/page/${file} ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
    COMMENT "embedding web/page/${file}")
endforeach()
add_library(fb_web STATIC src/hub.cpp src/components.cpp src/steer.cpp src/page.cpp
                          src/foxglove.cpp src/web.cpp src/ws_server.cpp
                          ${CMAKE_CURRENT_BINARY_DIR}/page_index_html.cpp
                          ${CMAKE_CURRENT_BINARY_DIR}/page_app_js.cpp)
set_source_files_properties(src/ws_server.cpp PROPERTIES COMPILE_OPTIONS "-std=c++17")
target_include_directories(fb_web PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(fb_web PUBLIC fb_blackboard PRIVATE fb_log fb_record fb_json
                                                          Threads::Threads)
add_executable(fb-web fb_web.cpp)
target_link_libraries(fb-web PRIVATE fb_web fb_log CLI11::CLI11)
