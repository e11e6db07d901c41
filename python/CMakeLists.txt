# The followball Python package: the native module (pybind11) over the blackboard and the
# component runtime, and the pure-Python rest (python/followball/). Importable from the build
# tree (PYTHONPATH=BUILD/python) and installed by cmake --install beside the SDK.
# The system's Python unless told otherwise: numpy, pytest and OpenCV come as Debian packages and
# live with it (a pyenv or venv interpreter earlier on PATH has none of them).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python3 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
set(FB_PYTHON ${Python3_EXECUTABLE} CACHE INTERNAL "the interpreter the package is built for")

pybind11_add_module(_followball MODULE src/module.cpp src/convert.cpp src/blackboard_py.cpp
                    src/component_py.cpp src/nao_py.cpp)
target_link_libraries(_followball PRIVATE fb_component fb_blackboard fb_nao_io)
set(fb_py_dir ${CMAKE_BINARY_DIR}/python/followball)
set_target_properties(_followball PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${fb_py_dir})
# The pure-Python files beside it in the build tree, so the package imports from there.
foreach(f __init__.py __init__.pyi nao.py nao.pyi py.typed)
  configure_file(followball/${f} ${fb_py_dir}/${f} COPYONLY)
endforeach()

# Where an interpreter looks under a prefix: Debian's own folder for /usr, else the standard
# layout of the interpreter built for (lib/python3.X/site-packages: what a venv or pyenv
# Python, or PYTHONPATH=PREFIX/lib/python3.X/site-packages, finds).
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(fb_py_default "lib/python3/dist-packages")
else()
  execute_process(
    COMMAND ${Python3_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_path('platlib', 'posix_prefix', {'base': '', 'platbase': ''}).lstrip('/'))"
    OUTPUT_VARIABLE fb_py_default OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
set(FB_PYTHON_INSTALL_DIR "${fb_py_default}" CACHE STRING
    "where cmake --install puts the followball package (relative to the prefix)")
install(TARGETS _followball LIBRARY DESTINATION ${FB_PYTHON_INSTALL_DIR}/followball)
install(FILES followball/__init__.py followball/__init__.pyi followball/nao.py
              followball/nao.pyi followball/py.typed
        DESTINATION ${FB_PYTHON_INSTALL_DIR}/followball)
install(CODE "message(STATUS \"followball's Python package: PYTHONPATH=\${CMAKE_INSTALL_PREFIX}/${FB_PYTHON_INSTALL_DIR}\")")
