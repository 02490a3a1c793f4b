# kappa_add_plugin(NAME SOURCES file... [TESTS file...] [LIBRARIES lib...])
# Builds one plugin shared library into the plugin folder of the build tree (the same
# relative place as in the install tree) and, if TESTS are given, a doctest suite
# registered with CTest that finds the plugins of this build.
function(kappa_add_plugin name)
  cmake_parse_arguments(ARG "" "" "SOURCES;TESTS;LIBRARIES" ${ARGN})
  set(target kappa_plugin_${name})
  add_library(${target} MODULE ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE kappa::framework ${ARG_LIBRARIES})
  set_target_properties(${target} PROPERTIES
    OUTPUT_NAME kappa_${name} PREFIX "lib"
    LIBRARY_OUTPUT_DIRECTORY ${KAPPA_PLUGIN_OUTPUT_DIR}
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    # Installed in <prefix>/lib/kappa/plugins: libkappa is two folders up.
    INSTALL_RPATH "$ORIGIN/../..")
  add_dependencies(kappa_plugins ${target})
  install(TARGETS ${target} LIBRARY DESTINATION ${KAPPA_PLUGIN_SUBDIR})
  if(KAPPA_BUILD_TESTS AND ARG_TESTS)
    kappa_add_test(plugin_${name} ${ARG_TESTS})
  endif()
endfunction()

# kappa_add_test(NAME file...): one doctest executable, registered with CTest.
function(kappa_add_test name)
  set(target kappa_test_${name})
  add_executable(${target} ${ARGN})
  target_link_libraries(${target} PRIVATE kappa::framework kappa_doctest_main)
  target_include_directories(${target} PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
  target_compile_definitions(${target} PRIVATE
    KAPPA_TEST_PLUGIN_DIR="${KAPPA_PLUGIN_OUTPUT_DIR}"
    KAPPA_SHARED_DATA_DIR="${KAPPA_SHARED_DATA_DIR}"
    KAPPA_BINARY_DIR="${CMAKE_BINARY_DIR}"
    KAPPA_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(${target} kappa_plugins)
  add_test(NAME ${name} COMMAND ${target})
endfunction()
