# Pictures and reports (libkappa_report): the offscreen renderer and its colour maps,
# PNG output (stb_image_write), SVG line plots and a run's HTML report folder. The kappa
# CLI and the tests of this folder link it; plugins do not (they see libkappa only).
file(GLOB KAPPA_REPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(kappa_report SHARED ${KAPPA_REPORT_SOURCES})
kappa_unity_build(kappa_report)  # cmake/KappaUnity.cmake
add_library(kappa::report ALIAS kappa_report)
set_target_properties(kappa_report PROPERTIES OUTPUT_NAME kappa_report EXPORT_NAME report
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)  # exports what its headers mark KAPPA_API
target_include_directories(kappa_report PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_include_directories(kappa_report PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(kappa_report PUBLIC kappa::framework PRIVATE TBB::tbb)
install(TARGETS kappa_report EXPORT kappaTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/kappa DESTINATION include)
