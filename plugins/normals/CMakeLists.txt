kappa_add_plugin(normals SOURCES normals.cpp)
