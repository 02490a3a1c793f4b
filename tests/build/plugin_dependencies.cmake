# The build order a clean build on 2 cores relies on (cmake/KappaPlugin.cmake,
# kappa_needs_plugins; docs/benchmarks.md, "Clean build"), checked in build.ninja with
# `ninja -t query`. For every target that loads the plugins at run time (USERS):
#   - its compiles do not wait for kappa_plugins, kappa_fixture_plugins or any shared
#     library or plugin to be linked;
#   - its link does wait for every plugin (PLUGINS), so building it builds them.
# cmake -DNINJA=... -DBUILD_DIR=... -DUSERS=a;b -DPLUGINS=/abs/libx.so;... -P plugin_dependencies.cmake
set(failures "")
foreach(user IN LISTS USERS)
  execute_process(COMMAND ${NINJA} -C ${BUILD_DIR} -t query cmake_object_order_depends_target_${user}
                  OUTPUT_VARIABLE compile_deps RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    list(APPEND failures "${user}: ninja -t query found no compile-order node")
    continue()
  endif()
  string(REGEX MATCHALL "\\|\\| [^\n]+" inputs "${compile_deps}")
  foreach(input IN LISTS inputs)
    string(REPLACE "|| " "" input "${input}")
    if(input MATCHES "^(kappa_plugins|kappa_fixture_plugins)$" OR input MATCHES "\\.so$")
      list(APPEND failures "${user}: its compiles wait for ${input}")
    endif()
  endforeach()
  execute_process(COMMAND ${NINJA} -C ${BUILD_DIR} -t inputs ${user} OUTPUT_VARIABLE all_inputs)
  foreach(plugin IN LISTS PLUGINS)
    file(RELATIVE_PATH plugin ${BUILD_DIR} ${plugin})
    string(FIND "${all_inputs}" "${plugin}\n" at)
    if(at EQUAL -1)
      list(APPEND failures "${user}: building it does not build ${plugin}")
    endif()
  endforeach()
endforeach()
list(LENGTH USERS n_users)
list(LENGTH PLUGINS n_plugins)
if(failures)
  list(JOIN failures "\n  " text)
  message(FATAL_ERROR "plugin dependencies:\n  ${text}")
endif()
message(STATUS "plugin dependencies: ${n_users} targets, compiles free, links after the ${n_plugins} plugins")
