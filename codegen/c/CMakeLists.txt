# c_generated/CMakeLists.txt - builds the controller on its own:
#   cmake -S c_generated -B build && cmake --build build && ctest --test-dir build
# Written by `pcs codegen` (copied from codegen/c/); relative paths only.
cmake_minimum_required(VERSION 3.16)
project(pcs_controller C)

option(PCS_BUILD_IPOPT "Build the Ipopt backend (needs coinor-libipopt-dev)" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

set(PCS_WARNINGS -Wall -Wextra -pedantic)

# The problem: CasADi-generated functions and generated data.
add_library(pcs_problem OBJECT pcs_nlp_funcs.c pcs_problem_data.c)
target_compile_options(pcs_problem PRIVATE -Wno-unused-parameter)
# The common controller logic (hand-written, from codegen/c/).
add_library(pcs_common OBJECT pcs_common.c)
target_compile_options(pcs_common PRIVATE ${PCS_WARNINGS} -Werror)

enable_testing()

if(PCS_BUILD_IPOPT)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(IPOPT REQUIRED ipopt)
  # Link libipopt alone: its own dependencies (MUMPS, LAPACK) come with it,
  # and Debian's ipopt.pc lists -llapack/-lblas whose dev links may be absent.
  find_library(PCS_IPOPT_LIBRARY NAMES ipopt HINTS ${IPOPT_LIBRARY_DIRS} REQUIRED)
  add_library(pcs_ipopt SHARED pcs_ipopt.c $<TARGET_OBJECTS:pcs_problem> $<TARGET_OBJECTS:pcs_common>)
  target_include_directories(pcs_ipopt PRIVATE ${IPOPT_INCLUDE_DIRS})
  target_compile_options(pcs_ipopt PRIVATE ${PCS_WARNINGS} ${IPOPT_CFLAGS_OTHER})
  target_link_libraries(pcs_ipopt PRIVATE ${PCS_IPOPT_LIBRARY} m)
  add_executable(pcs_main_ipopt main_pcs.c)
  target_compile_options(pcs_main_ipopt PRIVATE ${PCS_WARNINGS} -Werror)
  target_link_libraries(pcs_main_ipopt PRIVATE pcs_ipopt m)
  add_test(NAME pcs_smoke_ipopt COMMAND pcs_main_ipopt)
endif()
