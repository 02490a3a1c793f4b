# kappa_add_plugin(NAME SOURCES file... [TESTS file...] [LIBRARIES lib...])
# Builds one plugin shared library into KAPPA_PLUGIN_OUTPUT_DIR and installs it into
# <prefix>/KAPPA_PLUGIN_SUBDIR; if TESTS are given, a doctest suite (linked with
# kappa::testing, which brings the doctest main) registered with CTest that loads the
# plugins of KAPPA_TEST_PLUGIN_DIRS.
#
# The same file serves kappa's own build (plugins/*/CMakeLists.txt) and plugin projects
# out of tree, where the installed kappaConfig.cmake includes it after find_package(kappa):
#   in tree      output: build/<preset>/lib/kappa/plugins (where bin/kappa looks),
#                tests load that folder;
#   out of tree  output: <build>/kappa-plugins (kappa --plugin-dir <build>/kappa-plugins),
#                tests load it, then the installed plugins (KAPPA_INSTALLED_PLUGIN_DIR);
#                `cmake --install` puts the plugin into <CMAKE_INSTALL_PREFIX>/lib/kappa/plugins
#                (with CMAKE_INSTALL_PREFIX = kappa's prefix, the installed kappa loads it).
# Set KAPPA_PLUGIN_OUTPUT_DIR, KAPPA_PLUGIN_SUBDIR or KAPPA_BUILD_TESTS before the first
# call to change them. docs/plugins.md, "Out of tree".
include_guard(GLOBAL)
include(GNUInstallDirs)

if(NOT DEFINED KAPPA_PLUGIN_SUBDIR)
  set(KAPPA_PLUGIN_SUBDIR ${CMAKE_INSTALL_LIBDIR}/kappa/plugins)
endif()
if(NOT DEFINED KAPPA_PLUGIN_OUTPUT_DIR)
  set(KAPPA_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/kappa-plugins)
endif()
if(NOT DEFINED KAPPA_BUILD_TESTS)
  set(KAPPA_BUILD_TESTS ON)
endif()
if(NOT DEFINED KAPPA_TEST_PLUGIN_DIRS)
  set(KAPPA_TEST_PLUGIN_DIRS ${KAPPA_PLUGIN_OUTPUT_DIR})
  if(DEFINED KAPPA_INSTALLED_PLUGIN_DIR)
    list(APPEND KAPPA_TEST_PLUGIN_DIRS ${KAPPA_INSTALLED_PLUGIN_DIR})
  endif()
endif()
if(NOT DEFINED KAPPA_SHARED_DATA_DIR)
  set(KAPPA_SHARED_DATA_DIR "")
endif()
if(NOT TARGET kappa_plugins)
  add_custom_target(kappa_plugins)
endif()

function(kappa_add_plugin name)
  cmake_parse_arguments(ARG "" "" "SOURCES;TESTS;LIBRARIES" ${ARGN})
  set(target kappa_plugin_${name})
  add_library(${target} MODULE ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE kappa::kappa ${ARG_LIBRARIES})
  set_target_properties(${target} PROPERTIES
    OUTPUT_NAME kappa_${name} PREFIX "lib"
    LIBRARY_OUTPUT_DIRECTORY ${KAPPA_PLUGIN_OUTPUT_DIR}
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    # Installed in <prefix>/lib/kappa/plugins: libkappa is two folders up.
    INSTALL_RPATH "$ORIGIN/../..")
  add_dependencies(kappa_plugins ${target})
  set_property(GLOBAL APPEND PROPERTY KAPPA_PLUGIN_TARGETS ${target})
  get_property(users GLOBAL PROPERTY KAPPA_PLUGIN_USERS)
  foreach(user IN LISTS users)
    add_dependencies(${user} ${target})
  endforeach()
  install(TARGETS ${target} LIBRARY DESTINATION ${KAPPA_PLUGIN_SUBDIR})
  if(KAPPA_BUILD_TESTS AND ARG_TESTS)
    kappa_add_test(plugin_${name} ${ARG_TESTS})
  endif()
endfunction()

# kappa_needs_plugins(TARGET): TARGET loads the plugins of this project at run time (a
# test suite, the CLI, the Python module), so building it builds them, whether they are
# added before or after this call. It depends on each plugin target rather than on the
# custom target kappa_plugins: with Ninja, a custom target holds back every compile of
# the targets that depend on it until it is complete, that is until every plugin, and
# before them libkappa, is linked; a library target holds back only TARGET's link. So in
# a clean build the compiles of the CLI and of the suites run while libkappa and the
# plugins are still being built (docs/benchmarks.md, "Clean build").
function(kappa_needs_plugins target)
  set_property(GLOBAL APPEND PROPERTY KAPPA_PLUGIN_USERS ${target})
  get_property(plugins GLOBAL PROPERTY KAPPA_PLUGIN_TARGETS)
  if(plugins)
    add_dependencies(${target} ${plugins})
  endif()
endfunction()

# kappa_add_test(NAME file...): one doctest executable linked with kappa::testing,
# registered with CTest; it depends on the plugins of this project.
function(kappa_add_test name)
  set(target kappa_test_${name})
  add_executable(${target} ${ARGN})
  target_link_libraries(${target} PRIVATE kappa::kappa kappa::testing)
  string(REPLACE ";" ":" plugin_dirs "${KAPPA_TEST_PLUGIN_DIRS}")
  target_compile_definitions(${target} PRIVATE
    KAPPA_TEST_PLUGIN_DIRS="${plugin_dirs}"
    KAPPA_SHARED_DATA_DIR="${KAPPA_SHARED_DATA_DIR}")
  if(KAPPA_IN_TREE)  # kappa's own suites: their support headers and paths of this build
    target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
    target_compile_definitions(${target} PRIVATE
      KAPPA_TEST_PLUGIN_DIR="${KAPPA_PLUGIN_OUTPUT_DIR}"
      KAPPA_BINARY_DIR="${PROJECT_BINARY_DIR}"
      KAPPA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    # The suites' own code is compiled at -O1 in Release (the last -O wins): it is a third
    # of the build's CPU time and mostly calls into libkappa and the plugins, which stay at
    # the Release -O2 they are tested at (docs/benchmarks.md, "Clean build").
    target_compile_options(${target} PRIVATE $<$<CONFIG:Release>:-O1>)
    kappa_unity_build(${target})  # cmake/KappaUnity.cmake
  endif()
  kappa_needs_plugins(${target})
  add_test(NAME ${name} COMMAND ${target})
endfunction()
