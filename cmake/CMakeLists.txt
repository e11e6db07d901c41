# The installed SDK (cmake --install BUILD --prefix P): the programs, the headers and the static
# libraries of the blackboard, the component runtime and the robot's I/O contract, a CMake
# package (find_package(followball CONFIG): followball::blackboard, followball::component,
# followball::nao_io) and followball.pc for pkg-config. This folder exists for that role alone.
#
# Static libraries: a component is one executable that runs on the robot by itself (nothing to
# install beside it), and the library makes no ABI promise yet.

set(fb_programs fbd fbctl fb-imgdump fb-launch fb-video fb-ballperception fb-head fb-turn
                fb-gostraight fb-followball fb-posture fb-eval fb-judge fb-bridge fb-sim fb-record
                fb-replay fb-web)
foreach(p ${fb_programs})
  if(TARGET ${p})
    install(TARGETS ${p} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()

install(TARGETS fb_blackboard fb_component fb_nao_io EXPORT followballTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/shm_blackboard/include/fb
                  ${CMAKE_SOURCE_DIR}/components/runtime/include/fb
                  ${CMAKE_SOURCE_DIR}/nao_io/include/fb
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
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
