# Installs the build tree to a fresh prefix and runs the installed kappa from a folder
# that has nothing to do with the build or the source: the binary must find libkappa
# and its plugins on its own (RPATH and KAPPA_PLUGIN_RELATIVE_TO_BIN, see the top
# CMakeLists.txt), and the installed headers must be enough for a plugin.
# Variables: BUILD_DIR, WORK_DIR, CXX, CCACHE (optional); PYTHON and PYTHON_DIR (the
# interpreter and the module's folder below the prefix) where the Python module was built.
cmake_minimum_required(VERSION 3.25)

# check(MESSAGE CONDITION...): fails the test with MESSAGE unless if(CONDITION) holds.
function(check message)
  if(NOT (${ARGN}))
    message(FATAL_ERROR "install test: ${message}")
  endif()
endfunction()

file(REMOVE_RECURSE "${WORK_DIR}")
set(prefix "${WORK_DIR}/prefix with space")
set(elsewhere "${WORK_DIR}/elsewhere")
file(MAKE_DIRECTORY "${elsewhere}")

execute_process(COMMAND "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${prefix}"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
check("cmake --install failed (${rc}): ${out}${err}" rc EQUAL 0)
foreach(f bin/kappa include/kappa/kappa.h include/kappa/plugin.h include/kappa/linear_solver.h
          include/kappa/optimizer.h include/kappa/mesh_io.h include/kappa/report.h include/kappa/export.h
          include/kappa/testing/run.h lib/cmake/kappa/kappaConfig.cmake lib/cmake/kappa/kappaConfigVersion.cmake
          lib/cmake/kappa/kappaTargets.cmake lib/cmake/kappa/KappaPlugin.cmake)
  check("${f} is not installed" EXISTS "${prefix}/${f}")
endforeach()
file(GLOB plugins "${prefix}/lib*/kappa/plugins/libkappa_*.so")
list(LENGTH plugins n_plugins)
check("no plugin installed under lib/kappa/plugins" n_plugins GREATER 0)

# No library path help from the environment: the binary must manage alone.
set(run "${CMAKE_COMMAND}" -E env --unset=LD_LIBRARY_PATH --unset=KAPPA_PLUGIN_PATH)

# No RUNPATH into the build tree (that would hide a broken install while the build exists).
find_program(READELF readelf)
if(READELF)
  execute_process(COMMAND "${READELF}" -d "${prefix}/bin/kappa" OUTPUT_VARIABLE dyn)
  string(FIND "${dyn}" "${BUILD_DIR}" at)
  check("the installed kappa has a RUNPATH into the build tree:\n${dyn}" at EQUAL -1)
  string(FIND "${dyn}" "$ORIGIN" at)
  check("the installed kappa has no $ORIGIN-relative RUNPATH:\n${dyn}" NOT at EQUAL -1)
endif()

execute_process(COMMAND ${run} "${prefix}/bin/kappa" plugins WORKING_DIRECTORY "${elsewhere}"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
check("installed `kappa plugins` failed (${rc}): ${out}${err}" rc EQUAL 0)
string(FIND "${out}" "minimal" at)
check("installed `kappa plugins` does not list the class minimal:\n${out}" NOT at EQUAL -1)

execute_process(COMMAND ${run} "${prefix}/bin/kappa" demo -o demo-out WORKING_DIRECTORY "${elsewhere}"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
check("installed `kappa demo` failed (${rc}): ${out}${err}" rc EQUAL 0)
foreach(f catenoid.obj catenoid_fields.ply cylinder.obj history.json recipe.json report/index.html)
  check("`kappa demo` did not write demo-out/${f}:\n${out}${err}" EXISTS "${elsewhere}/demo-out/${f}")
endforeach()
string(REGEX MATCH "max relative radial error against the catenoid[^:]*: ([0-9.]+)%" m "${out}")
check("`kappa demo` printed no catenoid error:\n${out}" m)
check("the installed demo's catenoid error is ${CMAKE_MATCH_1}%:\n${out}" CMAKE_MATCH_1 LESS 2)

# The installed Python module (where it was built: PYTHON, PYTHON_DIR) imports from the
# prefix with no build-tree help and finds libkappa and the plugins on its own.
if(PYTHON AND PYTHON_DIR)
  set(module_dir "${prefix}/${PYTHON_DIR}")
  file(GLOB modules "${module_dir}/kappa*.so")
  check("the Python module is not installed in ${module_dir}" modules)
  if(READELF)
    execute_process(COMMAND "${READELF}" -d ${modules} OUTPUT_VARIABLE dyn)
    string(FIND "${dyn}" "${BUILD_DIR}" at)
    check("the installed Python module has a RUNPATH into the build tree:\n${dyn}" at EQUAL -1)
  endif()
  execute_process(COMMAND ${run} "PYTHONPATH=${module_dir}" "${PYTHON}" -c
                          "import kappa; assert 'minimal' in kappa.classes(); print(kappa.__file__)"
                  WORKING_DIRECTORY "${elsewhere}" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  check("the installed Python module does not import or find its plugins (${rc}): ${out}${err}" rc EQUAL 0)
  string(FIND "${out}" "${module_dir}" at)
  check("python imported kappa from elsewhere than the prefix: ${out}" at EQUAL 0)
endif()

# The CMake package: a project with find_package(kappa) in which every installed header is
# the only include of its own translation unit, built against kappa::kappa, kappa::testing
# and kappa::report of the prefix (the headers must compile on their own).
file(GLOB headers RELATIVE "${prefix}/include" "${prefix}/include/kappa/*.h" "${prefix}/include/kappa/testing/*.h")
list(LENGTH headers n_headers)
check("fewer than 25 headers installed (${n_headers})" n_headers GREATER 24)
set(project_dir "${WORK_DIR}/headers")
string(CONCAT project_text "cmake_minimum_required(VERSION 3.25)\nproject(kappa_headers LANGUAGES CXX)\n"
                 "set(CMAKE_CXX_STANDARD 20)\nfind_package(kappa 0.1 REQUIRED)\n"
                 "add_library(headers OBJECT)\n"
                 "target_compile_definitions(headers PRIVATE KAPPA_TEST_PLUGIN_DIRS=\"\")\n"
                 "target_link_libraries(headers PRIVATE kappa::kappa kappa::testing kappa::report)\n")
set(i 0)
foreach(h ${headers})
  math(EXPR i "${i} + 1")
  file(WRITE "${project_dir}/h${i}.cpp" "#include <${h}>\n")
  string(APPEND project_text "target_sources(headers PRIVATE h${i}.cpp)\n")
endforeach()
file(WRITE "${project_dir}/CMakeLists.txt" "${project_text}")
set(launcher)
if(CCACHE)
  set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${CCACHE})
endif()
execute_process(COMMAND "${CMAKE_COMMAND}" -S "${project_dir}" -B "${project_dir}/build" -G Ninja
                        "-DCMAKE_PREFIX_PATH=${prefix}" "-DCMAKE_CXX_COMPILER=${CXX}" ${launcher}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
check("find_package(kappa) from the prefix failed:\n${out}${err}" rc EQUAL 0)
execute_process(COMMAND "${CMAKE_COMMAND}" --build "${project_dir}/build" -j 2
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
check("an installed header does not compile on its own:\n${out}${err}" rc EQUAL 0)
message(STATUS "install test: ${n_headers} installed headers compile on their own against find_package(kappa)")
file(REMOVE_RECURSE "${WORK_DIR}")
message(STATUS "install test: installed to a temporary prefix, kappa demo ran from ${elsewhere}")
