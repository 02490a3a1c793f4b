# Installs the build tree to a fresh prefix and runs the installed kappa from a folder
# that has nothing to do with the build or the source: the binary must find libkappa
# and its plugins on its own (RPATH and KAPPA_PLUGIN_RELATIVE_TO_BIN, see the top
# CMakeLists.txt), and the installed headers must be enough for a plugin.
# Variables: BUILD_DIR, WORK_DIR, CXX, EIGEN_INCLUDE, SOURCE_DIR; PYTHON and PYTHON_DIR (the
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
          include/kappa/optimizer.h include/kappa/mesh_io.h include/kappa/report.h)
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

# The installed headers alone (with Eigen, nlohmann/json, fmt from the system) compile.
file(GLOB headers RELATIVE "${prefix}/include" "${prefix}/include/kappa/*.h")
set(tu "${WORK_DIR}/all_headers.cpp")
file(WRITE "${tu}" "// Every installed kappa header, compiled against the installed tree only.\n")
foreach(h ${headers})
  file(APPEND "${tu}" "#include <${h}>\n")
endforeach()
execute_process(COMMAND "${CXX}" -std=c++20 -fsyntax-only -I "${prefix}/include" -I "${EIGEN_INCLUDE}" "${tu}"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
check("the installed headers do not compile on their own:\n${err}" rc EQUAL 0)
file(REMOVE_RECURSE "${WORK_DIR}")
message(STATUS "install test: installed to a temporary prefix, kappa demo ran from ${elsewhere}")
