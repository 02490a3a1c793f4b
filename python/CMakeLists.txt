# The Python module `kappa` (docs/python.md). KAPPA_PYTHON (default ON) builds it where
# pybind11 and the Python 3 development files are found, and says so where they are not.
# The module goes into <prefix>/${KAPPA_PYTHON_INSTALL_DIR} and, in the build tree, into
# the same folder below the build folder; it finds libkappa.so through an $ORIGIN-relative
# RPATH and the plugins beside libkappa.so (PluginLoader::search_path), in both trees.
option(KAPPA_PYTHON "Build the Python module where pybind11 and the Python development files are found" ON)
set(KAPPA_PYTHON_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/python3/dist-packages" CACHE STRING
    "Folder of the Python module, relative to the install prefix (Debian's dist-packages layout)")
set(KAPPA_PYTHON_MODULE_DIR "" PARENT_SCOPE)
if(NOT KAPPA_PYTHON)
  return()
endif()

# The interpreter the tests run with must be the one the module is built for; prefer
# Debian's, for which scripts/setup-debian.sh installs numpy, pytest and pybind11.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 3.8 COMPONENTS Interpreter Development.Module QUIET)
if(Python3_Development.Module_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python3_Development.Module_FOUND OR NOT pybind11_FOUND)
  message(STATUS "kappa: the Python module is not built (needs pybind11 and the Python 3 development files: "
                 "Debian packages pybind11-dev python3-dev); the test 'python' will be skipped")
  return()
endif()

pybind11_add_module(kappa_python MODULE NO_EXTRAS kappa_module.cpp)
set(module_dir ${CMAKE_BINARY_DIR}/${KAPPA_PYTHON_INSTALL_DIR})
file(RELATIVE_PATH lib_from_module ${module_dir} ${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR})
set_target_properties(kappa_python PROPERTIES
  OUTPUT_NAME kappa
  LIBRARY_OUTPUT_DIRECTORY ${module_dir}
  INSTALL_RPATH "$ORIGIN/${lib_from_module}")
target_link_libraries(kappa_python PRIVATE kappa::framework)
# The bindings are compiled at -O1 in Release, like the CLI (apps/CMakeLists.txt): they
# convert arguments and call libkappa, which does the work at -O2.
target_compile_options(kappa_python PRIVATE $<$<CONFIG:Release>:-O1>)
kappa_needs_plugins(kappa_python)  # cmake/KappaPlugin.cmake
install(TARGETS kappa_python LIBRARY DESTINATION ${KAPPA_PYTHON_INSTALL_DIR})
set(KAPPA_PYTHON_MODULE_DIR ${module_dir} PARENT_SCOPE)
set(KAPPA_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)
