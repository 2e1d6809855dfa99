# c_generated/CMakeLists.txt - builds the controller on its own:
#   cmake -S c_generated -B build && cmake --build build && ctest --test-dir build
# Written by `pcs codegen` (copied from codegen/c/); relative paths only.
#
# Libraries (one per backend, all behind pcs_mpc.h):
#   libpcs_sqp.so        fixed-iteration SQP + dense QP, double   (ECU route)
#   libpcs_sqp_float.so  the same in single precision (-DPCS_FLOAT) when PCS_FLOAT=ON
#   libpcs_ipopt.so      Ipopt (Debian's coinor-libipopt-dev)    when PCS_BUILD_IPOPT=ON
# Executables per backend: <lib>_main (smoke test), <lib>_replay, <lib>_fuzz
# (seeded random/adversarial driver, pcs_fuzz.c), <lib>_memcheck (>= 200-step
# closed loop for valgrind) and <lib>_noalloc (the same with an interposed
# allocator: fails if pcs_step allocates; not with PCS_SANITIZE).
# -DPCS_SANITIZE=ON builds everything with AddressSanitizer +
# UndefinedBehaviorSanitizer (no recovery), into its own build folder:
#   cmake -S c_generated -B build/sanitize -DPCS_SANITIZE=ON -DPCS_BUILD_IPOPT=OFF
cmake_minimum_required(VERSION 3.16)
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

# ECU rules for the step path: C99, warnings are errors.
set(PCS_WARNINGS -Wall -Wextra -pedantic -Werror)
set(PCS_PROBLEM_SOURCES pcs_nlp_funcs.c pcs_problem_data.c)
if(PCS_SANITIZE)
  set(PCS_SAN_FLAGS -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all
                    -fno-omit-frame-pointer -g)
  add_compile_options(${PCS_SAN_FLAGS})
  add_link_options(${PCS_SAN_FLAGS})
endif()

enable_testing()

# pcs_add_backend(NAME SOURCES... [FLOAT]) - one shared library, its smoke test.
function(pcs_add_backend name)
  cmake_parse_arguments(ARG "FLOAT" "" "SOURCES" ${ARGN})
  add_library(${name} SHARED ${ARG_SOURCES} pcs_common.c ${PCS_PROBLEM_SOURCES})
  # CasADi's generated code has unused parameters; everything else is clean.
  set_source_files_properties(${PCS_PROBLEM_SOURCES} TARGET_DIRECTORY ${name}
                              PROPERTIES COMPILE_OPTIONS "-Wno-unused-parameter")
  target_compile_options(${name} PRIVATE ${PCS_WARNINGS})
  if(ARG_FLOAT)
    target_compile_definitions(${name} PRIVATE PCS_FLOAT casadi_real=float)
  endif()
  target_link_libraries(${name} PRIVATE m)
  add_executable(${name}_main main_pcs.c)
  target_compile_options(${name}_main PRIVATE ${PCS_WARNINGS})
  target_link_libraries(${name}_main PRIVATE ${name} m)
  add_test(NAME ${name}_smoke COMMAND ${name}_main)
  add_executable(${name}_replay pcs_replay.c)
  target_compile_options(${name}_replay PRIVATE ${PCS_WARNINGS})
  target_link_libraries(${name}_replay PRIVATE ${name} m)
  add_executable(${name}_fuzz pcs_fuzz.c)
  target_compile_options(${name}_fuzz PRIVATE ${PCS_WARNINGS})
  target_link_libraries(${name}_fuzz PRIVATE ${name} m)
  add_test(NAME ${name}_fuzz_smoke COMMAND ${name}_fuzz 2000 7)
  add_executable(${name}_memcheck pcs_memcheck.c)
  target_compile_options(${name}_memcheck PRIVATE ${PCS_WARNINGS})
  target_link_libraries(${name}_memcheck PRIVATE ${name} m)
  if(NOT PCS_SANITIZE)
    add_executable(${name}_noalloc pcs_memcheck.c pcs_noalloc.c)
    target_compile_definitions(${name}_noalloc PRIVATE PCS_NOALLOC_CHECK)
    target_compile_options(${name}_noalloc PRIVATE ${PCS_WARNINGS} -fno-builtin)
    target_link_libraries(${name}_noalloc PRIVATE ${name} m)
  endif()
endfunction()

pcs_add_backend(pcs_sqp SOURCES pcs_sqp.c pcs_qp.c)
if(PCS_FLOAT)
  pcs_add_backend(pcs_sqp_float SOURCES pcs_sqp.c pcs_qp.c FLOAT)
endif()

if(PCS_BUILD_IPOPT)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(IPOPT REQUIRED ipopt)
  # Link libipopt alone: its own dependencies (MUMPS, LAPACK) come with it,
  # and Debian's ipopt.pc lists -llapack/-lblas whose dev links may be absent.
  find_library(PCS_IPOPT_LIBRARY NAMES ipopt HINTS ${IPOPT_LIBRARY_DIRS} REQUIRED)
  pcs_add_backend(pcs_ipopt SOURCES pcs_ipopt.c)
  target_include_directories(pcs_ipopt PRIVATE ${IPOPT_INCLUDE_DIRS})
  target_compile_options(pcs_ipopt PRIVATE ${IPOPT_CFLAGS_OTHER})
  target_link_libraries(pcs_ipopt PRIVATE ${PCS_IPOPT_LIBRARY})
endif()
