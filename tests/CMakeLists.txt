# One doctest suite per folder, mirroring the source tree; plugin suites are declared
# by each plugin's kappa_add_plugin(... TESTS ...).
foreach(suite framework report solvers plugins apps)
  file(GLOB suite_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${suite}/*.cpp)
  if(suite_sources)
    kappa_add_test(${suite} ${suite_sources})
  endif()
endforeach()
if(TARGET kappa_test_report)
  target_link_libraries(kappa_test_report PRIVATE kappa::report)
endif()
if(TARGET kappa_test_apps AND TARGET kappa)
  target_compile_definitions(kappa_test_apps PRIVATE KAPPA_EXECUTABLE="$<TARGET_FILE:kappa>")
  add_dependencies(kappa_test_apps kappa)
  target_include_directories(kappa_test_apps PRIVATE ${STB_INCLUDE_DIR})
endif()

# A deliberately incompatible plugin for the loader tests (not in the plugin folder).
add_library(kappa_test_bad_abi_plugin MODULE support/bad_abi_plugin.cpp)
target_link_libraries(kappa_test_bad_abi_plugin PRIVATE kappa::framework)
set_target_properties(kappa_test_bad_abi_plugin PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/test-plugins)
if(TARGET kappa_test_plugins)
  add_dependencies(kappa_test_plugins kappa_test_bad_abi_plugin)
  target_compile_definitions(kappa_test_plugins PRIVATE
    KAPPA_TEST_BAD_PLUGIN="$<TARGET_FILE:kappa_test_bad_abi_plugin>"
    KAPPA_FRAMEWORK_LIBRARY="$<TARGET_FILE:kappa_framework>")
endif()
