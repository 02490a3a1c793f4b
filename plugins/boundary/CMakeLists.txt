kappa_add_plugin(boundary SOURCES boundary.cpp)
