# Top-level build: the controller in c_generated/ (which also builds on its own), the
# callback backend the Python reference runs behind (bindings/c/) and the C test programs
# (tests/c/).
#   cmake -S . -B build && cmake --build build && ctest --test-dir build
cmake_minimum_required(VERSION 3.18)
project(pcs C)
option(PCS_BUILD_CALLBACK "Build the callback backend for the Python reference (bindings/c)" ON)
# The project's test build compiles the fault-injection hook in (c_generated/ alone does not).
option(PCS_TEST_HOOKS "Compile the test-only fault-injection hook (pcs_inject_solver_failure)" ON)
enable_testing()
add_subdirectory(c_generated)
if(PCS_BUILD_CALLBACK AND NOT PCS_BUILD_SHARED)
  message(FATAL_ERROR "the callback backend is a shared library: add -DPCS_BUILD_CALLBACK=OFF with -DPCS_BUILD_SHARED=OFF")
endif()
if(PCS_BUILD_CALLBACK)
  add_subdirectory(bindings/c)
endif()
add_subdirectory(tests/c)
