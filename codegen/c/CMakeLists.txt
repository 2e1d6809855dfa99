# c_generated/CMakeLists.txt - builds the controller on its own, no Python needed:
#   cmake -S c_generated -B build/ecu && cmake --build build/ecu && ctest --test-dir build/ecu
# Relative paths only.  Layout: include/ (the public API: pcs_mpc.h, pcs_config.h),
# src/ (the step shell, the backends, private headers, generated code), examples/.
#
# Libraries (one per backend, all behind pcs_mpc.h):
#   libpcs_sqp.so        fixed-iteration SQP + dense QP, double   (ECU route)
#   libpcs_sqp_float.so  the same in single precision (-DPCS_FLOAT) when PCS_FLOAT=ON
#   libpcs_ipopt.so      Ipopt (Debian's coinor-libipopt-dev)    when PCS_BUILD_IPOPT=ON
# Each with the small example <lib>_main (a 40-step closed loop; ctest <lib>_smoke).
# The test programs (fuzz, memcheck, no-allocation proof, replay) live in the
# project's tests/c/ and build from the top-level CMakeLists.txt.
# -DPCS_SANITIZE=ON builds everything with AddressSanitizer +
# UndefinedBehaviorSanitizer (no recovery), into its own build folder.
cmake_minimum_required(VERSION 3.18)
project(pcs_controller C)

option(PCS_BUILD_IPOPT "Build the Ipopt backend (needs coinor-libipopt-dev)" ON)
option(PCS_FLOAT "Also build the single-precision SQP backend (libpcs_sqp_float)" ON)
option(PCS_SANITIZE "Build with -fsanitize=address,undefined (fuzz / CI sanitizer run)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# Where the controller's sources are (also for backends added from a parent project).
set(PCS_CONTROLLER_DIR "${CMAKE_CURRENT_LIST_DIR}" CACHE INTERNAL "c_generated/")
# ECU rules for the step path: C99, warnings are errors.
set(PCS_WARNINGS -Wall -Wextra -pedantic -Werror CACHE INTERNAL "")
set(PCS_SAN_FLAGS -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all
                  -fno-omit-frame-pointer -g CACHE INTERNAL "")
if(PCS_SANITIZE)
  add_compile_options(${PCS_SAN_FLAGS})
  add_link_options(${PCS_SAN_FLAGS})
endif()

enable_testing()

# pcs_add_backend(NAME SOURCES... [FLOAT] [NO_EXAMPLE]) - one shared library behind pcs_mpc.h:
# the step shell, the generated code and the backend's SOURCES (paths relative to c_generated/
# or absolute); with its example program and smoke test unless NO_EXAMPLE.
function(pcs_add_backend name)
  cmake_parse_arguments(ARG "FLOAT;NO_EXAMPLE" "" "SOURCES" ${ARGN})
  set(dir "${PCS_CONTROLLER_DIR}")
  set(generated "${dir}/src/pcs_nlp_funcs.c" "${dir}/src/pcs_fields.c" "${dir}/src/pcs_problem_data.c")
  set(sources "")
  foreach(s IN LISTS ARG_SOURCES)
    if(IS_ABSOLUTE "${s}")
      list(APPEND sources "${s}")
    else()
      list(APPEND sources "${dir}/${s}")
    endif()
  endforeach()
  add_library(${name} SHARED ${sources} "${dir}/src/pcs_common.c" ${generated})
  target_include_directories(${name} PUBLIC "${dir}/include" PRIVATE "${dir}/src")
  # CasADi's generated code has unused parameters; everything else is clean.  Its functions are
  # long: with debug info GCC would print a note that it drops variable tracking (-g builds).
  set(gen_opts "-Wno-unused-parameter")
  if(CMAKE_C_COMPILER_ID STREQUAL "GNU")
    list(APPEND gen_opts "-fno-var-tracking-assignments")
  endif()
  set_source_files_properties("${dir}/src/pcs_nlp_funcs.c" TARGET_DIRECTORY ${name}
                              PROPERTIES COMPILE_OPTIONS "${gen_opts}")
  target_compile_options(${name} PRIVATE ${PCS_WARNINGS})
  if(ARG_FLOAT)
    target_compile_definitions(${name} PRIVATE PCS_FLOAT casadi_real=float)
  endif()
  target_link_libraries(${name} PRIVATE m)
  if(NOT ARG_NO_EXAMPLE)
    add_executable(${name}_main "${dir}/examples/main_pcs.c")
    target_compile_options(${name}_main PRIVATE ${PCS_WARNINGS})
    target_link_libraries(${name}_main PRIVATE ${name} m)
    add_test(NAME ${name}_smoke COMMAND ${name}_main)
  endif()
endfunction()

pcs_add_backend(pcs_sqp SOURCES src/pcs_sqp.c src/pcs_qp.c)
if(PCS_FLOAT)
  pcs_add_backend(pcs_sqp_float SOURCES src/pcs_sqp.c src/pcs_qp.c FLOAT)
endif()

if(PCS_BUILD_IPOPT)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(IPOPT REQUIRED ipopt)
  # Link libipopt alone: its own dependencies (MUMPS, LAPACK) come with it,
  # and Debian's ipopt.pc lists -llapack/-lblas whose dev links may be absent.
  find_library(PCS_IPOPT_LIBRARY NAMES ipopt HINTS ${IPOPT_LIBRARY_DIRS} REQUIRED)
  pcs_add_backend(pcs_ipopt SOURCES src/pcs_ipopt.c)
  target_include_directories(pcs_ipopt PRIVATE ${IPOPT_INCLUDE_DIRS})
  target_compile_options(pcs_ipopt PRIVATE ${IPOPT_CFLAGS_OTHER})
  find_package(Threads REQUIRED)
  target_link_libraries(pcs_ipopt PRIVATE ${PCS_IPOPT_LIBRARY} Threads::Threads)
endif()
