# Every folder here is one plugin (one shared library); see docs/plugins.md.
# kappa_plugins (every plugin target) is created by cmake/KappaPlugin.cmake.
file(GLOB plugin_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${plugin_dirs})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
