# An out-of-tree plugin project against an installed kappa (docs/plugins.md, "Out of tree"):
#   cmake -S examples/weingarten -B build-weingarten -DCMAKE_PREFIX_PATH=<kappa prefix>
#   cmake --build build-weingarten && ctest --test-dir build-weingarten
#   kappa optimize MESH --plugin-dir build-weingarten/kappa-plugins --class linear-weingarten ...
# Not part of kappa's build; kappa's test example_weingarten builds it against an install.
cmake_minimum_required(VERSION 3.25)
project(kappa_weingarten VERSION 0.1.0 LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(kappa 0.1 REQUIRED)
enable_testing()

kappa_add_plugin(weingarten SOURCES weingarten.cpp TESTS test_weingarten.cpp)
