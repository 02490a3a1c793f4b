# The libraries libkappa is built from: one list for the main build and the fuzz build
# (tests/fuzz/CMakeLists.txt), which compiles the framework sources itself.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CGAL REQUIRED)
find_package(CHOLMOD REQUIRED)
find_package(TBB REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(ZLIB REQUIRED)
