file(GLOB KAPPA_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/kappa/*.cpp)
if(NOT KAPPA_APP_SOURCES)
  return()
endif()
add_executable(kappa ${KAPPA_APP_SOURCES})
kappa_unity_build(kappa)  # cmake/KappaUnity.cmake
target_link_libraries(kappa PRIVATE kappa::framework kappa::report CLI11::CLI11 TBB::tbb)
# The CLI's own code is compiled at -O1 in Release (the last -O wins): it parses options,
# reads and writes files and JSON and calls libkappa and the plugins, which do the numerical
# work at -O2. Its one unity batch is mostly CLI11, json and fmt code, and at -O1 it takes
# about a quarter less CPU to compile; the results are the same bit for bit
# (docs/benchmarks.md, "Clean build", round 3).
target_compile_options(kappa PRIVATE $<$<CONFIG:Release>:-O1>)
kappa_needs_plugins(kappa)  # cmake/KappaPlugin.cmake
install(TARGETS kappa RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
