cmake_minimum_required(VERSION 3.25)
project(kappa VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Discrete surfaces under curvature constraints by guided projection")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

option(KAPPA_BUILD_TESTS "Build the test suites" ON)
# Unity builds (issue 16 item 3; docs/benchmarks.md, "Clean build"): libkappa, the solvers,
# the report library, the CLI and kappa's own test suites compile their sources in batches
# of KAPPA_UNITY_BATCH_SIZE files, one translation unit each, so that the headers (Eigen,
# CGAL, json, CLI11, doctest) are parsed and their inline code compiled and optimised once
# per batch instead of once per file. OFF compiles file by file (the rebuild after editing
# one file is then shorter). kappa_unity_build() (cmake/KappaUnity.cmake) applies it.
option(KAPPA_UNITY_BUILD "Compile the libraries, the CLI and the test suites as unity batches" ON)
set(KAPPA_UNITY_BATCH_SIZE 16 CACHE STRING "Source files per unity batch (KAPPA_UNITY_BUILD)")

# Build tree mirrors the install tree: bin/kappa finds ../lib/kappa/plugins.
include(GNUInstallDirs)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_BINDIR})
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR})
set(KAPPA_PLUGIN_SUBDIR ${CMAKE_INSTALL_LIBDIR}/kappa/plugins)
set(KAPPA_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/${KAPPA_PLUGIN_SUBDIR})
file(RELATIVE_PATH KAPPA_PLUGIN_RELATIVE_TO_BIN
     ${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_BINDIR} ${KAPPA_PLUGIN_OUTPUT_DIR})
# The same folder seen from lib/, where libkappa.so is: how a program that is not in bin/
# (the Python module) finds the plugins (PluginLoader::search_path).
file(RELATIVE_PATH KAPPA_PLUGIN_RELATIVE_TO_LIB
     ${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR} ${KAPPA_PLUGIN_OUTPUT_DIR})
# Installed, bin/kappa finds lib/libkappa.so through an $ORIGIN-relative RPATH and the
# plugins through KAPPA_PLUGIN_RELATIVE_TO_BIN, so a prefix can be moved or put anywhere
# (README: cmake --install build/release --prefix ~/.local). The libraries in lib/
# find each other the same way; the plugins set their own RPATH (cmake/KappaPlugin.cmake).
set(CMAKE_BUILD_RPATH_USE_ORIGIN ON)
file(RELATIVE_PATH KAPPA_LIB_RELATIVE_TO_BIN
     ${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_BINDIR} ${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR})
set(CMAKE_INSTALL_RPATH "$ORIGIN/${KAPPA_LIB_RELATIVE_TO_BIN}")

include(KappaDependencies)
find_package(CLI11 REQUIRED)
find_path(STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)

add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)
# Release optimises at -O2 instead of CMake's -O3 (the last -O wins): 2-7% less compile
# time for the optimised code, and the same results bit for bit (kappa optimize's meshes
# and histories under seven classes; docs/benchmarks.md, "Clean build").
add_compile_options($<$<CONFIG:Release>:-O2>)
# GCC's garbage collector of its own memory is not run (a minimum heap of 4 GiB before the
# first collection): the same object files byte for byte (GCC documents these parameters as
# having no effect on code generation), 3-6% less CPU for a large unit, for up to about
# 0.5 GB more memory per compile (libkappa's analysis batch: 2.4 instead of 1.9 GB at
# most; docs/benchmarks.md, "Clean build", round 3).
add_compile_options("$<$<CXX_COMPILER_ID:GNU>:--param=ggc-min-expand=100;--param=ggc-min-heapsize=4194304>")

# The test kit (kappa::testing, testing/) is built and installed either way: out-of-tree
# plugin projects link it (docs/plugins.md, "Out of tree").
find_package(doctest REQUIRED)
if(KAPPA_BUILD_TESTS)
  enable_testing()
  # Tests read the shared meshes by path and skip when the folder is absent.
  set(KAPPA_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Shared test meshes")
endif()

set(KAPPA_IN_TREE ON)
include(KappaUnity)
include(KappaPlugin)

# The order of the folders is the order of build.ninja, in which Ninja 1.11 starts the steps
# that are ready (seen in .ninja_log): in a clean build the CLI's and the Python module's
# long translation units start before the plugins' shorter ones and the suites, so that no
# long step runs alone at the end (docs/benchmarks.md, "Clean build").
add_subdirectory(solvers)
add_subdirectory(framework)
add_subdirectory(testing)
add_subdirectory(report)
add_subdirectory(apps)
add_subdirectory(python)
add_subdirectory(plugins)
if(KAPPA_BUILD_TESTS)
  add_subdirectory(tests)
endif()

# The CMake package: find_package(kappa) gives kappa::kappa, kappa::testing, kappa::report
# and kappa_add_plugin (cmake/kappaConfig.cmake.in).
include(CMakePackageConfigHelpers)
set(KAPPA_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/kappa)
install(EXPORT kappaTargets NAMESPACE kappa:: DESTINATION ${KAPPA_CMAKE_DIR})
configure_package_config_file(cmake/kappaConfig.cmake.in ${CMAKE_BINARY_DIR}/kappaConfig.cmake
  INSTALL_DESTINATION ${KAPPA_CMAKE_DIR} PATH_VARS KAPPA_PLUGIN_SUBDIR CMAKE_INSTALL_BINDIR)
# 0.x: a minor version bump may break plugins (docs/plugins.md, "ABI policy").
write_basic_package_version_file(${CMAKE_BINARY_DIR}/kappaConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/kappaConfig.cmake ${CMAKE_BINARY_DIR}/kappaConfigVersion.cmake
              cmake/KappaPlugin.cmake DESTINATION ${KAPPA_CMAKE_DIR})
