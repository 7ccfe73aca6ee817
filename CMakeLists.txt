# Builds mechsyn._core, the compiled physics, with nanobind (driven by scikit-build-core from pyproject.toml).
cmake_minimum_required(VERSION 3.18...3.31)
# Without a C++ compiler, project() stops the build here with CMake's "No CMAKE_CXX_COMPILER could be found"
# (mechsyn needs a C++17 compiler: g++ >= 9 or clang++ >= 10).
project(mechsyn_core LANGUAGES CXX)

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(nanobind CONFIG REQUIRED)
find_package(Threads REQUIRED)

nanobind_add_module(_core NB_STATIC src/core/module.cpp)
target_compile_features(_core PRIVATE cxx_std_17)
set_target_properties(_core PROPERTIES CXX_EXTENSIONS OFF)
target_link_libraries(_core PRIVATE Threads::Threads)
# IEEE semantics are part of the results: no fast-math (the interval rounding and the long double polish rely
# on it) and no contraction into FMA (the double kernels give the bits of the numpy oracle).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(_core PRIVATE -O2 -Wall -Wextra -Wpedantic -fno-fast-math -ffp-contract=off
                                       -fno-finite-math-only)
endif()
install(TARGETS _core LIBRARY DESTINATION mechsyn)
