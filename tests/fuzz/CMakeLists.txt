# libFuzzer targets (issue 13 item 5): the OBJ, OFF and PLY readers, the recipe parser and
# resolver, and mesh validation. A project of its own, built with clang only:
#   CC=clang CXX=clang++ cmake -S tests/fuzz -B build/fuzz && cmake --build build/fuzz -j2
# tests/fuzz/run.sh builds and runs each target (seeds, time limits). The framework and
# solver sources are compiled again here with coverage instrumentation and the address
# and undefined-behaviour sanitizers, into one static library the targets share.
cmake_minimum_required(VERSION 3.22)
project(kappa_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): CXX=clang++")
endif()
set(KAPPA_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../..)
list(APPEND CMAKE_MODULE_PATH ${KAPPA_ROOT}/cmake)
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()
include(KappaDependencies)

set(KAPPA_FUZZ_FLAGS -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined)
file(GLOB_RECURSE FRAMEWORK_SOURCES ${KAPPA_ROOT}/framework/src/*.cpp)
file(GLOB SOLVER_SOURCES ${KAPPA_ROOT}/solvers/src/*.cpp)
add_library(kappa_fuzz_framework STATIC ${FRAMEWORK_SOURCES} ${SOLVER_SOURCES})
target_include_directories(kappa_fuzz_framework PUBLIC ${KAPPA_ROOT}/framework/include ${KAPPA_ROOT}/solvers/include
                                                PRIVATE ${KAPPA_ROOT}/framework/src)
target_compile_options(kappa_fuzz_framework PRIVATE ${KAPPA_FUZZ_FLAGS} -fsanitize=fuzzer-no-link)
target_compile_definitions(kappa_fuzz_framework PRIVATE KAPPA_VERSION="fuzz" KAPPA_PLUGIN_RELATIVE_TO_BIN="." KAPPA_PLUGIN_RELATIVE_TO_LIB=".")
target_link_libraries(kappa_fuzz_framework
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json fmt::fmt CGAL::CGAL TBB::tbb CHOLMOD::CHOLMOD ZLIB::ZLIB
         ${CMAKE_DL_LIBS})

foreach(target obj off ply recipe validate)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_include_directories(fuzz_${target} PRIVATE ${KAPPA_ROOT}/framework/src)
  target_compile_options(fuzz_${target} PRIVATE ${KAPPA_FUZZ_FLAGS} -fsanitize=fuzzer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${target} PRIVATE kappa_fuzz_framework)
endforeach()
