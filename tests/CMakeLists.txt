# One doctest suite per folder, mirroring the source tree; plugin suites are declared
# by each plugin's kappa_add_plugin(... TESTS ...). The largest suite first: Ninja starts
# ready steps in the order of build.ninja, so the apps suite's long batch no longer runs
# alone at the end of a clean build (docs/benchmarks.md, "Clean build", round 3).
foreach(suite apps framework plugins report solvers)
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
  # -O0 instead of the suites' -O1 (the last -O wins): this suite runs bin/kappa and reads
  # what it writes, its own code does no numerical work; about a quarter less CPU to compile
  # (docs/benchmarks.md, "Clean build", round 3).
  target_compile_options(kappa_test_apps PRIVATE $<$<CONFIG:Release>:-O0>)
  target_include_directories(kappa_test_apps PRIVATE ${STB_INCLUDE_DIR})
endif()

# Bad and test-only plugins (tests/plugins/fixtures), each alone in its own folder of
# test-plugins so that `kappa --plugin-dir` can load one of them: a wrong ABI version,
# a throwing register function, a duplicate name, no entry point, a wrong gradient, a term
# whose set-up aborts the process.
set(KAPPA_FIXTURE_PLUGIN_DIR ${CMAKE_BINARY_DIR}/test-plugins)
add_custom_target(kappa_fixture_plugins)
set(fixture_targets "")
foreach(fixture bad_abi throws duplicate no_entry wrong_gradient crash_setup)
  add_library(kappa_fixture_${fixture} MODULE plugins/fixtures/${fixture}.cpp)
  target_link_libraries(kappa_fixture_${fixture} PRIVATE kappa::framework)
  set_target_properties(kappa_fixture_${fixture} PROPERTIES
    OUTPUT_NAME kappa_fixture_${fixture} PREFIX "lib"
    LIBRARY_OUTPUT_DIRECTORY ${KAPPA_FIXTURE_PLUGIN_DIR}/${fixture})
  add_dependencies(kappa_fixture_plugins kappa_fixture_${fixture})
  list(APPEND fixture_targets kappa_fixture_${fixture})
endforeach()
foreach(suite plugins apps)
  if(TARGET kappa_test_${suite})
    # On the fixture targets themselves, not on kappa_fixture_plugins: the suite's compiles
    # need not wait for them (kappa_needs_plugins in cmake/KappaPlugin.cmake says why).
    add_dependencies(kappa_test_${suite} ${fixture_targets})
    target_compile_definitions(kappa_test_${suite} PRIVATE
      KAPPA_FIXTURE_PLUGIN_DIR="${KAPPA_FIXTURE_PLUGIN_DIR}"
      KAPPA_FRAMEWORK_LIBRARY="$<TARGET_FILE:kappa_framework>")
  endif()
endforeach()

# The build order of kappa_needs_plugins (cmake/KappaPlugin.cmake), checked in build.ninja:
# the compiles of the CLI, the Python module and the suites start without waiting for the
# plugins; their links wait for every plugin (tests/build/plugin_dependencies.cmake).
if(CMAKE_GENERATOR MATCHES "Ninja")
  get_property(plugin_users GLOBAL PROPERTY KAPPA_PLUGIN_USERS)
  get_property(plugin_targets GLOBAL PROPERTY KAPPA_PLUGIN_TARGETS)
  set(plugin_files "")
  foreach(plugin IN LISTS plugin_targets)
    list(APPEND plugin_files "$<TARGET_FILE:${plugin}>")
  endforeach()
  add_test(NAME build_order
           COMMAND ${CMAKE_COMMAND} -DNINJA=${CMAKE_MAKE_PROGRAM} -DBUILD_DIR=${CMAKE_BINARY_DIR}
                   "-DUSERS=${plugin_users}" "-DPLUGINS=${plugin_files}"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/build/plugin_dependencies.cmake)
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
                   -DEIGEN_INCLUDE=${KAPPA_EIGEN_INCLUDE}
                   "-DPYTHON=$<$<TARGET_EXISTS:kappa_python>:${KAPPA_PYTHON_EXECUTABLE}>"
                   "-DPYTHON_DIR=$<$<TARGET_EXISTS:kappa_python>:${KAPPA_PYTHON_INSTALL_DIR}>"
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

# Issue 16 item 2: the command and recipe blocks of README.md and docs/*.md run as
# written (tests/docs/doc_blocks.py; each block carries a doc-test marker).
find_package(Python3 COMPONENTS Interpreter QUIET)
if(TARGET kappa AND Python3_Interpreter_FOUND)
  add_test(NAME docs
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/docs/doc_blocks.py
                   ${PROJECT_SOURCE_DIR} $<TARGET_FILE_DIR:kappa>)
  set_tests_properties(docs PROPERTIES TIMEOUT 900)
endif()

# Issue 15 item 7: the Python module's pytest suite (python/tests), against the build tree
# and the CLI's results; skipped (exit 77) where the module or pytest / numpy are missing.
if(TARGET kappa)
  if(NOT KAPPA_PYTHON_EXECUTABLE)
    set(KAPPA_PYTHON_EXECUTABLE python3)
  endif()
  add_test(NAME python
           COMMAND bash ${PROJECT_SOURCE_DIR}/python/tests/run_tests.sh "${KAPPA_PYTHON_MODULE_DIR}"
                   ${KAPPA_PYTHON_EXECUTABLE} $<TARGET_FILE:kappa> ${PROJECT_SOURCE_DIR})
  set_tests_properties(python PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()
