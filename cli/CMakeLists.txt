find_package(nlohmann_json REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_executable(fbctl fbctl.cpp fbctl_cli.cpp fbctl_common.cpp local_target.cpp local_variables.cpp local_log.cpp
                     local_components.cpp snapshot.cpp)
# fb_component for the step order's one derivation (fb/step_order.hpp): fbctl order.
target_link_libraries(fbctl PRIVATE fb_blackboard fb_json fb_component CLI11::CLI11)
if(FB_BUILD_BRIDGE)
  target_sources(fbctl PRIVATE remote_target.cpp remote.cpp)
  target_link_libraries(fbctl PRIVATE fb_dds)
else()
  target_sources(fbctl PRIVATE remote_unavailable.cpp) # --remote says it was not built
endif()
add_executable(fb-imgdump imgdump.cpp)
target_link_libraries(fb-imgdump PRIVATE fb_blackboard fb_nao_frame ${OpenCV_LIBS})
add_dependencies(fbctl fb-imgdump)
# Bash completion, next to the binaries: source build/bin/fbctl-completion.bash
configure_file(fbctl-completion.bash ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/fbctl-completion.bash COPYONLY)
install(FILES fbctl-completion.bash DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions
        RENAME fbctl)
