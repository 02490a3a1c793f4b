# Issue 15 item 2: the out-of-tree example examples/weingarten against an installed kappa.
# Installs the build tree to a fresh prefix, configures the example there with
# find_package(kappa), builds its plugin and doctest suite, runs the suite, runs
# `kappa optimize --plugin-dir ... --class linear-weingarten` on a generated cylinder, then
# installs the plugin into the prefix and checks that the installed kappa lists its classes
# without --plugin-dir.
# Variables: BUILD_DIR, SOURCE_DIR, WORK_DIR, CXX, CCACHE (optional).
cmake_minimum_required(VERSION 3.25)

function(check message)
  if(NOT (${ARGN}))
    message(FATAL_ERROR "example test: ${message}")
  endif()
endfunction()

file(REMOVE_RECURSE "${WORK_DIR}")
set(prefix "${WORK_DIR}/prefix")
set(build "${WORK_DIR}/build")
set(run "${CMAKE_COMMAND}" -E env --unset=LD_LIBRARY_PATH --unset=KAPPA_PLUGIN_PATH)

execute_process(COMMAND "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${prefix}"
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
check("cmake --install failed (${rc}): ${err}" rc EQUAL 0)

set(launcher)
if(CCACHE)
  set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${CCACHE})
endif()
execute_process(COMMAND "${CMAKE_COMMAND}" -S "${SOURCE_DIR}/examples/weingarten" -B "${build}" -G Ninja
                        "-DCMAKE_PREFIX_PATH=${prefix}" "-DCMAKE_INSTALL_PREFIX=${prefix}"
                        "-DCMAKE_CXX_COMPILER=${CXX}" -DCMAKE_BUILD_TYPE=Release ${launcher}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
check("configuring the example with find_package(kappa) failed:\n${out}${err}" rc EQUAL 0)
execute_process(COMMAND "${CMAKE_COMMAND}" --build "${build}" -j 2
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
check("building the example failed:\n${out}${err}" rc EQUAL 0)
check("the example's plugin was not built" EXISTS "${build}/kappa-plugins/libkappa_weingarten.so")

execute_process(COMMAND ${run} ctest --test-dir "${build}" --output-on-failure
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
check("the example's doctest suite failed:\n${out}${err}" rc EQUAL 0)
string(FIND "${out}" "plugin_weingarten" at)
check("ctest did not run the suite plugin_weingarten:\n${out}" NOT at EQUAL -1)

# The CLI with the out-of-tree plugin: H = 1/2 on a perturbed cylinder of radius 1.
execute_process(COMMAND ${run} "${prefix}/bin/kappa" gen cylinder --perturb 0.02 -o "${WORK_DIR}/cylinder.obj"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
check("kappa gen failed (${rc}): ${out}${err}" rc EQUAL 0)
execute_process(COMMAND ${run} "${prefix}/bin/kappa" optimize "${WORK_DIR}/cylinder.obj"
                        --plugin-dir "${build}/kappa-plugins" --class linear-weingarten --param a=1 --param b=0 --param c=0.5
                        --iterations 20 -o "${WORK_DIR}/result.obj" --history "${WORK_DIR}/history.json" --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
check("kappa optimize --class linear-weingarten failed (${rc}):\n${out}${err}" rc EQUAL 0)
check("kappa optimize wrote no result" EXISTS "${WORK_DIR}/result.obj")
string(REGEX MATCH "target estimated by [^:]*: \\|aH\\+bK-c\\| initial ([0-9.e+-]+) -> result ([0-9.e+-]+)" m "${out}")
check("the summary does not report the class's estimate |aH+bK-c|:\n${out}" m)
set(initial ${CMAKE_MATCH_1})
set(result ${CMAKE_MATCH_2})
check("|aH+bK-c| did not fall (${initial} -> ${result}):\n${out}" result LESS initial)
file(READ "${WORK_DIR}/history.json" history)
string(JSON source GET "${history}" paraboloid source)
string(JSON quantity GET "${history}" paraboloid quantity)
string(JSON c GET "${history}" paraboloid class_parameters c)
check("history.paraboloid is ${quantity} from ${source} with c = ${c}"
      source STREQUAL "class" AND quantity STREQUAL "|aH+bK-c|" AND c EQUAL 0.5)

# Installed into the prefix, the installed kappa loads it by itself.
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${build}" RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
check("installing the example failed: ${err}" rc EQUAL 0)
execute_process(COMMAND ${run} "${prefix}/bin/kappa" plugins RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
check("installed `kappa plugins` failed (${rc}): ${out}${err}" rc EQUAL 0)
# The plugin and both classes, each at the start of its line (willmore-umbilic is another class).
foreach(name weingarten linear-weingarten umbilic)
  string(REGEX MATCH "\n  ${name} " m "${out}")
  check("the installed kappa does not list ${name}:\n${out}" m)
endforeach()
file(REMOVE_RECURSE "${WORK_DIR}")
message(STATUS "example test: examples/weingarten built against the install, its suite passed, "
               "|aH+bK-c| ${initial} -> ${result} with kappa optimize")
