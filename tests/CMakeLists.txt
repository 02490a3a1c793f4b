# One doctest suite per folder, mirroring the source tree; plugin suites are declared
# by each plugin's kappa_add_plugin(... TESTS ...).
foreach(suite framework report solvers plugins apps)
  file(GLOB suite_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${suite}/*.cpp)
  if(suite_sources)
    kappa_add_test(${suite} ${suite_sources})
  endif()
endforeach()
if(TARGET kappa_test_framework)
  target_link_libraries(kappa_test_framework PRIVATE ZLIB::ZLIB)  # gzip test inputs
endif()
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

# `cmake --install` to a temporary prefix, then the installed kappa runs its demo from
# an unrelated folder and every installed header compiles on its own in a project that
# finds the package (tests/install/install_test.cmake). example_weingarten builds the
# out-of-tree example examples/weingarten against an install and runs it
# (tests/install/example_test.cmake).
if(TARGET kappa)
  add_test(NAME install
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR}
                   -DWORK_DIR=${CMAKE_BINARY_DIR}/install-test -DCXX=${CMAKE_CXX_COMPILER}
                   -DCCACHE=${CCACHE_PROGRAM}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.cmake)
  set_tests_properties(install PROPERTIES TIMEOUT 900)
  add_test(NAME example_weingarten
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                   -DWORK_DIR=${CMAKE_BINARY_DIR}/example-test -DCXX=${CMAKE_CXX_COMPILER}
                   -DCCACHE=${CCACHE_PROGRAM}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/install/example_test.cmake)
  set_tests_properties(example_weingarten PROPERTIES TIMEOUT 600)
endif()

# Issue 14 item 5: `kappa batch --slurm --submit` on a single-node Slurm started on
# localhost (scripts/slurm-localhost.sh); skipped where Slurm cannot start (not root,
# packages absent). `ctest -L slurm` runs it alone.
if(TARGET kappa)
  add_test(NAME slurm
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_test.sh $<TARGET_FILE:kappa>
                   ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/slurm-test ${CMAKE_COMMAND})
  set_tests_properties(slurm PROPERTIES LABELS slurm SKIP_RETURN_CODE 77 TIMEOUT 240 RUN_SERIAL TRUE)
endif()
