# The installed SDK (cmake --install BUILD --prefix P): the programs, the headers and the static
# libraries of the blackboard, the component runtime and the robot's I/O contract, a CMake
# package (find_package(followball CONFIG): followball::blackboard, followball::log,
# followball::component, followball::nao_io) and followball.pc for pkg-config. This folder exists for that role alone.
#
# Static libraries: a component is one executable that runs on the robot by itself (nothing to
# install beside it), and the library makes no ABI promise yet.

set(fb_programs fbd fbctl fb-imgdump fb-launch fb-video fb-ballperception fb-head fb-turn
                fb-gostraight fb-followball fb-posture fb-walk fb-eval fb-judge fb-bridge fb-sim fb-record
                fb-replay fb-web fb-lola fb-camera)
foreach(p ${fb_programs})
  if(TARGET ${p})
    install(TARGETS ${p} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()

install(TARGETS fb_blackboard fb_log fb_component fb_nao_io EXPORT followballTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
# The user SDK's headers, named one by one (as Cyclone lists its public headers): what a component
# or a tool needs. fbd's (daemon.hpp), the kernel probe's (kernel.hpp), the tools' usage line
# (usage.hpp), the runtime's step order (step_order.hpp) and registry protocol
# (runtime_protocol.hpp), the privileged operations (privileged.hpp: the clock's driver, replica
# and forced writes) and the frame conversions (frame.hpp, whose OpenCV library is not installed)
# stay in the tree. tests/helpers/sdk_template_test.sh checks the installed list is exactly this one.
set(fb_sdk_core activation.hpp blackboard.hpp blob.hpp follower.hpp log.hpp os.hpp result.hpp
                subscription.hpp types.hpp waitset.hpp)
set(fb_sdk_nao actuators.hpp camera.hpp io.hpp joints.hpp nao_v6.hpp)
list(TRANSFORM fb_sdk_core PREPEND ${CMAKE_SOURCE_DIR}/shm_blackboard/include/fb/)
list(TRANSFORM fb_sdk_nao PREPEND ${CMAKE_SOURCE_DIR}/nao_io/include/fb/nao/)
install(FILES ${fb_sdk_core} ${CMAKE_SOURCE_DIR}/components/runtime/include/fb/component.hpp
              ${CMAKE_SOURCE_DIR}/components/runtime/include/fb/typed_record.hpp
              ${CMAKE_SOURCE_DIR}/shm_blackboard/log/include/fb/logging.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fb)
install(FILES ${fb_sdk_nao} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fb/nao)
install(EXPORT followballTargets NAMESPACE followball::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/followball)

include(CMakePackageConfigHelpers)
configure_package_config_file(followballConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/followballConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/followball)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/followballConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/followballConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/followballConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/followball)

# Relocatable: the prefix is found from where the .pc file is (cmake --install --prefix P).
file(RELATIVE_PATH FB_PC_TO_PREFIX "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
configure_file(followball.pc.in ${CMAKE_CURRENT_BINARY_DIR}/followball.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/followball.pc
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# The share folder: the launch files (and the demo's scenario beside them) and the examples, at
# <prefix>/share/followball. fb-launch finds it from its own folder (FB_SHARE_FROM_BIN) — a
# launch file's ${share}, `fb-launch NAME` — and the build tree mirrors it with links to the
# sources, so both work the same from a build and from an install.
install(DIRECTORY ${CMAKE_SOURCE_DIR}/launch ${CMAKE_SOURCE_DIR}/examples USE_SOURCE_PERMISSIONS
        DESTINATION ${CMAKE_INSTALL_DATADIR}/followball)
set(fb_build_share ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/${FB_SHARE_FROM_BIN})
file(MAKE_DIRECTORY ${fb_build_share})
foreach(d launch examples)
  file(CREATE_LINK ${CMAKE_SOURCE_DIR}/${d} ${fb_build_share}/${d} SYMBOLIC)
endforeach()
