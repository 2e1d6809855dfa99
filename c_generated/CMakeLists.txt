# Copied by `pcs codegen` from codegen/c/CMakeLists.txt: do not edit here; edit the source and run `pcs codegen`.
# c_generated/CMakeLists.txt - builds the controller on its own, no Python needed:
#   cmake -S c_generated -B build/ecu && cmake --build build/ecu && ctest --test-dir build/ecu
# Cortex-M4F (bare metal; .ci/cross):
#   cmake -S c_generated -B build/m4f -DCMAKE_TOOLCHAIN_FILE=cmake/arm-cortex-m4f.cmake -DPCS_BUILD_IPOPT=OFF \
#         -DPCS_BUILD_FMU=OFF -DPCS_BUILD_SHARED=OFF && cmake --build build/m4f --target pcs_sqp_float_static
# Relative paths only.  Layout: include/ (the public API: pcs_mpc.h, pcs_config.h),
# src/ (the step shell, the backends, private headers, generated code), examples/.
#
# Libraries (one per backend, all behind pcs_mpc.h):
#   libpcs_sqp.so/.a        fixed-iteration SQP + dense QP, double   (ECU route)
#   libpcs_sqp_float.so/.a  the same in single precision (-DPCS_FLOAT) when PCS_FLOAT=ON
#   libpcs_ipopt.so         Ipopt (Debian's coinor-libipopt-dev)    when PCS_BUILD_IPOPT=ON
# Each with the small example <lib>_main (a 40-step closed loop; ctest <lib>_smoke).
# The SQP backends come as shared and static libraries (CMake targets <lib> and <lib>_static).
#
# Install (cmake --install BUILD --prefix PREFIX):
#   include/pcs/pcs_mpc.h, pcs_config.h       the public API
#   lib/libpcs_sqp.{so,a}, ...                the libraries
#   lib/cmake/pcs/pcsConfig.cmake, ...        find_package(pcs): targets pcs::pcs_sqp,
#                                             pcs::pcs_sqp_static, pcs::pcs_sqp_float[_static],
#                                             pcs::pcs_ipopt
#   lib/pkgconfig/pcs_sqp.pc, ...             pkg-config (relocatable: paths from ${pcfiledir})
#   share/pcs/examples/main_pcs.c             the example
#   share/pcs/pcs.a2l, pcs_float.a2l          the A2L of the calibration, output and counters (double, float build)
#
# FMU binaries (PCS_BUILD_FMU, ON): fmu/sqp/pcs_fmu.so and fmu/sqp-float/pcs_fmu.so in the build
# tree, zipped with modelDescription.xml by `pcs export-fmu OUT.fmu --backend sqp|sqp-float`.
# The test programs (fuzz, memcheck, no-allocation proof, replay) live in the
# project's tests/c/ and build from the top-level CMakeLists.txt.
# -DPCS_SANITIZE=ON builds everything with AddressSanitizer +
# UndefinedBehaviorSanitizer (no recovery), into its own build folder.
cmake_minimum_required(VERSION 3.18)
# The package version is the API version of pcs_mpc.h (PCS_API_VERSION_MAJOR/MINOR/PATCH).
file(STRINGS "${CMAKE_CURRENT_LIST_DIR}/include/pcs_mpc.h" _pcs_ver REGEX "^#define PCS_API_VERSION_(MAJOR|MINOR|PATCH) ")
foreach(_part MAJOR MINOR PATCH)
  string(REGEX REPLACE ".*PCS_API_VERSION_${_part} ([0-9]+).*" "\\1" PCS_VERSION_${_part} "${_pcs_ver}")
endforeach()
project(pcs_controller VERSION ${PCS_VERSION_MAJOR}.${PCS_VERSION_MINOR}.${PCS_VERSION_PATCH} LANGUAGES C)
include(GNUInstallDirs)

option(PCS_BUILD_IPOPT "Build the Ipopt backend (needs coinor-libipopt-dev)" ON)
option(PCS_FLOAT "Also build the single-precision SQP backend (libpcs_sqp_float)" ON)
option(PCS_SANITIZE "Build with -fsanitize=address,undefined (fuzz / CI sanitizer run)" OFF)
option(PCS_TEST_HOOKS "Compile the test-only fault-injection hook (pcs_inject_solver_failure)" OFF)
option(PCS_BUILD_FMU "Build the FMI 2.0 co-simulation binaries of the SQP backends (pcs export-fmu)" ON)
option(PCS_BUILD_SHARED "Build the shared libraries and the examples (OFF for a bare-metal cross-build)" ON)
set(PCS_IPOPT_LINEAR_SOLVER "dense" CACHE STRING
    "The Ipopt backend's KKT solver: dense (src/pcs_kkt.c through Ipopt's MA27 loader entry) or mumps (Ipopt's own)")
set_property(CACHE PCS_IPOPT_LINEAR_SOLVER PROPERTY STRINGS dense mumps)
if(NOT PCS_BUILD_SHARED AND (PCS_BUILD_IPOPT OR PCS_BUILD_FMU))
  message(FATAL_ERROR "-DPCS_BUILD_SHARED=OFF builds the static SQP libraries only: add -DPCS_BUILD_IPOPT=OFF "
                      "-DPCS_BUILD_FMU=OFF (the Ipopt backend and the FMU are shared objects)")
endif()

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

# pcs_add_backend(NAME SOURCES... [FLOAT] [NO_EXAMPLE] [STATIC] [INSTALL]) - one shared library
# behind pcs_mpc.h: the step shell, the generated code and the backend's SOURCES (paths relative
# to c_generated/ or absolute); with its example program and smoke test unless NO_EXAMPLE; also a
# static library NAME_static (file libNAME.a) with STATIC; installed and exported with INSTALL.
set(PCS_INSTALL_TARGETS "" CACHE INTERNAL "")
function(pcs_add_backend name)
  cmake_parse_arguments(ARG "FLOAT;NO_EXAMPLE;STATIC;INSTALL" "" "SOURCES" ${ARGN})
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
  # compiled once, linked into the shared and (STATIC) the static library
  add_library(${name}_objects OBJECT ${sources} "${dir}/src/pcs_common.c" ${generated})
  target_include_directories(${name}_objects PUBLIC "$<BUILD_INTERFACE:${dir}/include>" PRIVATE "${dir}/src")
  set_target_properties(${name}_objects PROPERTIES POSITION_INDEPENDENT_CODE ON)
  # CasADi's generated code has unused parameters; everything else is clean.  Its functions are
  # long: with debug info GCC would print a note that it drops variable tracking (-g builds).
  set(gen_opts "-Wno-unused-parameter")
  if(CMAKE_C_COMPILER_ID STREQUAL "GNU")
    list(APPEND gen_opts "-fno-var-tracking-assignments")
  endif()
  set_source_files_properties("${dir}/src/pcs_nlp_funcs.c" TARGET_DIRECTORY ${name}_objects
                              PROPERTIES COMPILE_OPTIONS "${gen_opts}")
  target_compile_options(${name}_objects PRIVATE ${PCS_WARNINGS})
  if(ARG_FLOAT)
    target_compile_definitions(${name}_objects PRIVATE PCS_FLOAT casadi_real=float)
  endif()
  if(PCS_TEST_HOOKS)
    target_compile_definitions(${name}_objects PRIVATE PCS_TEST_HOOKS)
  endif()
  set(kinds "")
  if(PCS_BUILD_SHARED)
    list(APPEND kinds SHARED)
  endif()
  if(ARG_STATIC)
    list(APPEND kinds STATIC)
  endif()
  foreach(kind IN LISTS kinds)
    set(t ${name})
    if(kind STREQUAL "STATIC")
      set(t ${name}_static)
    endif()
    add_library(${t} ${kind} $<TARGET_OBJECTS:${name}_objects>)
    set_target_properties(${t} PROPERTIES OUTPUT_NAME ${name})
    target_include_directories(${t} PUBLIC "$<BUILD_INTERFACE:${dir}/include>"
                                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/pcs>")
    target_link_libraries(${t} PRIVATE m)
    if(ARG_FLOAT)
      # the caller's PCS_CONFIG_TAG must name the float build (pcs_init returns BAD_CONFIG otherwise)
      target_compile_definitions(${t} INTERFACE PCS_FLOAT)
    endif()
    if(ARG_INSTALL)
      set(PCS_INSTALL_TARGETS ${PCS_INSTALL_TARGETS} ${t} CACHE INTERNAL "")
    endif()
  endforeach()
  if(ARG_INSTALL)
    # pkg-config, relocatable (no absolute path): the prefix is found from the .pc file's folder
    string(REGEX REPLACE "[^/]+" ".." up "${CMAKE_INSTALL_LIBDIR}/pkgconfig")
    set(cflags "-I\${includedir}")
    set(libs "-L\${libdir} -l${name}")
    if(NOT PCS_BUILD_SHARED)
      set(libs "${libs} -lm") # a static archive only: its dependencies on the link line
    endif()
    if(ARG_FLOAT)
      set(cflags "${cflags} -DPCS_FLOAT")
    endif()
    file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/pkgconfig/${name}.pc"
         "prefix=\${pcfiledir}/${up}\nlibdir=\${prefix}/${CMAKE_INSTALL_LIBDIR}\n"
         "includedir=\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}/pcs\n\n"
         "Name: ${name}\nDescription: pcs controller (Precision Cooling Strategy NMPC), backend ${name}\n"
         "Version: ${PROJECT_VERSION}\nCflags: ${cflags}\nLibs: ${libs}\n"
         "Libs.private: -lm\n")
    install(FILES "${CMAKE_CURRENT_BINARY_DIR}/pkgconfig/${name}.pc"
            DESTINATION "${CMAKE_INSTALL_LIBDIR}/pkgconfig")
  endif()
  if(NOT ARG_NO_EXAMPLE AND PCS_BUILD_SHARED)
    add_executable(${name}_main "${dir}/examples/main_pcs.c")
    target_compile_options(${name}_main PRIVATE ${PCS_WARNINGS})
    target_link_libraries(${name}_main PRIVATE ${name} m)
    add_test(NAME ${name}_smoke COMMAND ${name}_main)
  endif()
endfunction()

pcs_add_backend(pcs_sqp SOURCES src/pcs_sqp.c src/pcs_qp.c STATIC INSTALL)
if(PCS_FLOAT)
  pcs_add_backend(pcs_sqp_float SOURCES src/pcs_sqp.c src/pcs_qp.c FLOAT STATIC INSTALL)
endif()

# pcs_add_fmu(BACKEND_LIB SUBDIR [FLOAT]) - the FMU binary of a backend: fmu/pcs_fmu.c over the backend's
# objects, a module named pcs_fmu.so (the FMU's modelIdentifier) in fmu/SUBDIR/ of the build tree,
# exporting the fmi2* functions only (a linker version script), so that it coexists with the pcs
# libraries in one process.
function(pcs_add_fmu lib subdir)
  cmake_parse_arguments(ARG "FLOAT" "" "" ${ARGN})
  set(dir "${PCS_CONTROLLER_DIR}")
  set(t ${lib}_fmu)
  string(REPLACE "pcs_" "pcs_fmu_" t "${lib}")
  string(REPLACE "pcs_fmu_sqp" "pcs_fmu" t "${t}")
  add_library(${t} MODULE "${dir}/fmu/pcs_fmu.c" $<TARGET_OBJECTS:${lib}_objects>)
  target_include_directories(${t} PRIVATE "${dir}/include" "${dir}/fmu")
  target_compile_options(${t} PRIVATE ${PCS_WARNINGS})
  if(ARG_FLOAT)
    target_compile_definitions(${t} PRIVATE PCS_FLOAT)
  endif()
  file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/fmu/pcs_fmu.map" "{\n  global: fmi2*;\n  local: *;\n};\n")
  if(CMAKE_C_COMPILER_ID STREQUAL "GNU" OR CMAKE_C_COMPILER_ID MATCHES "Clang")
    target_link_options(${t} PRIVATE "-Wl,--version-script=${CMAKE_CURRENT_BINARY_DIR}/fmu/pcs_fmu.map")
  endif()
  target_link_libraries(${t} PRIVATE m)
  set_target_properties(${t} PROPERTIES PREFIX "" OUTPUT_NAME pcs_fmu
                        LIBRARY_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/fmu/${subdir}")
endfunction()

if(PCS_BUILD_FMU)
  pcs_add_fmu(pcs_sqp sqp)
  if(PCS_FLOAT)
    pcs_add_fmu(pcs_sqp_float sqp-float FLOAT)
  endif()
endif()

if(PCS_BUILD_IPOPT)
  set(_pcs_no_ipopt "the Ipopt backend needs Ipopt's development files (Debian: apt-get install "
      "coinor-libipopt-dev pkg-config); install them, or configure with -DPCS_BUILD_IPOPT=OFF to build "
      "the SQP backends only")
  find_package(PkgConfig)
  if(NOT PKG_CONFIG_FOUND)
    message(FATAL_ERROR "pkg-config not found: ${_pcs_no_ipopt}")
  endif()
  pkg_check_modules(IPOPT ipopt)
  if(NOT IPOPT_FOUND)
    message(FATAL_ERROR "pkg-config module 'ipopt' (ipopt.pc) not found: ${_pcs_no_ipopt}")
  endif()
  # Link libipopt alone: its own dependencies (MUMPS, LAPACK) come with it,
  # and Debian's ipopt.pc lists -llapack/-lblas whose dev links may be absent.
  find_library(PCS_IPOPT_LIBRARY NAMES ipopt HINTS ${IPOPT_LIBRARY_DIRS})
  if(NOT PCS_IPOPT_LIBRARY)
    message(FATAL_ERROR "libipopt not found (ipopt.pc names ${IPOPT_LIBRARY_DIRS}): ${_pcs_no_ipopt}")
  endif()
  # The dense KKT solver needs the linear-solver loader's LSL_setMA27 (Ipopt 3.11's HSLLoader.h); an Ipopt
  # without it (3.14 dropped it) keeps MUMPS, and says so.
  set(_pcs_kkt "${PCS_IPOPT_LINEAR_SOLVER}")
  if(_pcs_kkt STREQUAL "dense")
    include(CheckSymbolExists)
    set(CMAKE_REQUIRED_INCLUDES ${IPOPT_INCLUDE_DIRS})
    set(CMAKE_REQUIRED_LIBRARIES ${PCS_IPOPT_LIBRARY})
    unset(PCS_IPOPT_HAVE_LSL_SETMA27 CACHE) # checked on every configure: the Ipopt found may have changed
    check_symbol_exists(LSL_setMA27 "HSLLoader.h" PCS_IPOPT_HAVE_LSL_SETMA27)
    unset(CMAKE_REQUIRED_INCLUDES)
    unset(CMAKE_REQUIRED_LIBRARIES)
    if(NOT PCS_IPOPT_HAVE_LSL_SETMA27)
      message(WARNING "pcs: this Ipopt has no LSL_setMA27 (HSLLoader.h): the Ipopt backend uses MUMPS")
      set(_pcs_kkt "mumps")
    endif()
  elseif(NOT _pcs_kkt STREQUAL "mumps")
    message(FATAL_ERROR "PCS_IPOPT_LINEAR_SOLVER=${PCS_IPOPT_LINEAR_SOLVER}: choose dense or mumps")
  endif()
  # the KKT solver the build uses (tests read it from the cache)
  set(PCS_IPOPT_KKT "${_pcs_kkt}" CACHE INTERNAL "the Ipopt backend's KKT solver in this build")
  if(_pcs_kkt STREQUAL "dense")
    pcs_add_backend(pcs_ipopt SOURCES src/pcs_ipopt.c src/pcs_kkt.c INSTALL)
    target_compile_definitions(pcs_ipopt_objects PRIVATE PCS_IPOPT_DENSE_KKT)
  else()
    pcs_add_backend(pcs_ipopt SOURCES src/pcs_ipopt.c INSTALL)
  endif()
  target_include_directories(pcs_ipopt_objects PRIVATE ${IPOPT_INCLUDE_DIRS})
  target_compile_options(pcs_ipopt_objects PRIVATE ${IPOPT_CFLAGS_OTHER})
  find_package(Threads REQUIRED)
  target_link_libraries(pcs_ipopt PRIVATE ${PCS_IPOPT_LIBRARY} Threads::Threads)
endif()

# Install: the public headers, the libraries, find_package(pcs) and the example.
install(FILES include/pcs_mpc.h include/pcs_config.h DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/pcs")
install(TARGETS ${PCS_INSTALL_TARGETS} EXPORT pcsTargets
        LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}" ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}")
install(EXPORT pcsTargets NAMESPACE pcs:: DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/pcs")
include(CMakePackageConfigHelpers)
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/pcsConfig.cmake"
     "# find_package(pcs): the pcs controller's libraries as imported targets pcs::<backend>[_static]\n"
     "include(\"\${CMAKE_CURRENT_LIST_DIR}/pcsTargets.cmake\")\n")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/pcsConfigVersion.cmake"
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/pcsConfig.cmake" "${CMAKE_CURRENT_BINARY_DIR}/pcsConfigVersion.cmake"
        DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/pcs")
install(FILES examples/main_pcs.c DESTINATION "${CMAKE_INSTALL_DATADIR}/pcs/examples")
install(FILES pcs.a2l pcs_float.a2l DESTINATION "${CMAKE_INSTALL_DATADIR}/pcs")
