file(GLOB KAPPA_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/kappa/*.cpp)
if(NOT KAPPA_APP_SOURCES)
  return()
endif()
add_executable(kappa ${KAPPA_APP_SOURCES})
kappa_unity_build(kappa)  # cmake/KappaUnity.cmake
target_link_libraries(kappa PRIVATE kappa::framework kappa::report CLI11::CLI11 TBB::tbb)
kappa_needs_plugins(kappa)  # cmake/KappaPlugin.cmake
install(TARGETS kappa RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
