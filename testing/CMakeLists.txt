# The test kit for plugin authors (kappa::testing, installed): doctest's main, the test
# meshes built in code (kappa/testing/meshes.h, analytic.h), the plugins of a test
# executable (plugins.h) and run_class (run.h); the term checks are libkappa's
# (kappa/term_check.h). kappa's own suites use it the same way (cmake/KappaPlugin.cmake).
add_library(kappa_testing STATIC src/doctest_main.cpp)
add_library(kappa::testing ALIAS kappa_testing)
set_target_properties(kappa_testing PROPERTIES EXPORT_NAME testing)
target_include_directories(kappa_testing PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(kappa_testing PUBLIC kappa::kappa doctest::doctest)
# doctest's runner (its main and implementation) at -O1 in Release, like the suites it is
# linked into (cmake/KappaPlugin.cmake, kappa_add_test).
target_compile_options(kappa_testing PRIVATE $<$<CONFIG:Release>:-O1>)
install(TARGETS kappa_testing EXPORT kappaTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/kappa DESTINATION include)
