# Top-level build: the controller in c_generated/ (which also builds on its own).
#   cmake -S . -B build && cmake --build build && ctest --test-dir build
cmake_minimum_required(VERSION 3.16)
project(pcs C)
enable_testing()
add_subdirectory(c_generated)
