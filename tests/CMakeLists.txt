# One doctest suite per folder, mirroring the source tree; plugin suites are declared
# by each plugin's kappa_add_plugin(... TESTS ...).
foreach(suite framework solvers plugins apps)
  file(GLOB suite_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${suite}/*.cpp)
  if(suite_sources)
    kappa_add_test(${suite} ${suite_sources})
  endif()
endforeach()
if(TARGET kappa_test_apps AND TARGET kappa)
  target_compile_definitions(kappa_test_apps PRIVATE KAPPA_EXECUTABLE="$<TARGET_FILE:kappa>")
  add_dependencies(kappa_test_apps kappa)
  target_include_directories(kappa_test_apps PRIVATE ${STB_INCLUDE_DIR})
endif()
