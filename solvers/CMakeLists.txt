# Linear solver back ends, linked into the framework library.
file(GLOB KAPPA_SOLVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(kappa_solvers STATIC ${KAPPA_SOLVER_SOURCES})
kappa_unity_build(kappa_solvers)  # cmake/KappaUnity.cmake
# Linked into libkappa, which exports only what kappa/linear_solver.h marks KAPPA_API.
set_target_properties(kappa_solvers PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(kappa_solvers PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(kappa_solvers PUBLIC Eigen3::Eigen PRIVATE CHOLMOD::CHOLMOD fmt::fmt TBB::tbb ${CMAKE_DL_LIBS})
target_include_directories(kappa_solvers PRIVATE ${CMAKE_SOURCE_DIR}/framework/include)
# The library itself is linked into libkappa; its header is public (optimizer.h and
# every plugin that picks a solver include it), so it is installed with the others.
install(DIRECTORY include/kappa DESTINATION include)
