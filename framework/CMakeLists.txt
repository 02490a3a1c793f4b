# The core library (libkappa): mesh, IO, variables, terms, problem, optimizer, recipe,
# plugin loader. Plugins and apps link against it. Sources are grouped by topic in
# src/<topic>/ (see docs/architecture.md); every .cpp below src/ is part of the library.
file(GLOB_RECURSE KAPPA_FRAMEWORK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(kappa_framework SHARED ${KAPPA_FRAMEWORK_SOURCES})
# Batches of 8, not KAPPA_UNITY_BATCH_SIZE (16): libkappa's batches of 16 took a larger share
# of a clean build's CPU (28% instead of 22%; docs/benchmarks.md, "Clean build").
kappa_unity_build(kappa_framework BATCH 8)  # cmake/KappaUnity.cmake
add_library(kappa::framework ALIAS kappa_framework)
add_library(kappa::kappa ALIAS kappa_framework)  # the installed package's name (kappa::kappa)
# A deliberate ABI (docs/plugins.md, "ABI policy"): only what the public headers mark
# KAPPA_API (kappa/export.h) is exported; the template instantiations of CGAL, json, fmt,
# Eigen and TBB inside the library stay hidden.
set_target_properties(kappa_framework PROPERTIES OUTPUT_NAME kappa EXPORT_NAME kappa
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(kappa_framework PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(kappa_framework
  # kappa_solvers is linked into libkappa; installed, its header is in include/kappa.
  # TBB is public: kappa/linearized_term.h runs its groups with tbb::parallel_for.
  PUBLIC $<BUILD_INTERFACE:kappa_solvers> Eigen3::Eigen nlohmann_json::nlohmann_json fmt::fmt TBB::tbb
  PRIVATE CGAL::CGAL ZLIB::ZLIB ${CMAKE_DL_LIBS})
target_compile_definitions(kappa_framework PRIVATE
  KAPPA_VERSION="${PROJECT_VERSION}"
  KAPPA_PLUGIN_RELATIVE_TO_BIN="${KAPPA_PLUGIN_RELATIVE_TO_BIN}"
  KAPPA_PLUGIN_RELATIVE_TO_LIB="${KAPPA_PLUGIN_RELATIVE_TO_LIB}")
install(TARGETS kappa_framework EXPORT kappaTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/kappa DESTINATION include)
