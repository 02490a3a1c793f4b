kappa_add_plugin(minimal SOURCES minimal.cpp TESTS test_minimal.cpp)
