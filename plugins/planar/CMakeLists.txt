kappa_add_plugin(planar SOURCES planar.cpp TESTS test_planar.cpp)
