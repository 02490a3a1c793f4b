kappa_add_plugin(curvature_fit SOURCES curvature_fit.cpp TESTS test_curvature_fit.cpp)
