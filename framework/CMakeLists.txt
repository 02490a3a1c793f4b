# The core library (libkappa): mesh, IO, variables, terms, problem, optimizer, recipe,
# plugin loader. Plugins and apps link against it. Sources are grouped by topic in
# src/<topic>/ (see docs/architecture.md); every .cpp below src/ is part of the library.
file(GLOB_RECURSE KAPPA_FRAMEWORK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(kappa_framework SHARED ${KAPPA_FRAMEWORK_SOURCES})
add_library(kappa::framework ALIAS kappa_framework)
set_target_properties(kappa_framework PROPERTIES OUTPUT_NAME kappa)
target_include_directories(kappa_framework PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(kappa_framework
  PUBLIC kappa_solvers Eigen3::Eigen nlohmann_json::nlohmann_json fmt::fmt
  PRIVATE CGAL::CGAL TBB::tbb ZLIB::ZLIB ${CMAKE_DL_LIBS})
target_compile_definitions(kappa_framework PRIVATE
  KAPPA_VERSION="${PROJECT_VERSION}"
  KAPPA_PLUGIN_RELATIVE_TO_BIN="${KAPPA_PLUGIN_RELATIVE_TO_BIN}")
install(TARGETS kappa_framework LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/kappa DESTINATION include)
