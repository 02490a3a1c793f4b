kappa_add_plugin(minimal SOURCES minimal.cpp)
