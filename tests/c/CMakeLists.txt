# tests/c/CMakeLists.txt - the C test programs, per backend library of c_generated/
# (built from the top-level CMakeLists.txt):
#   <lib>_replay    replays recorded inputs through pcs_step (golden test, callgrind counts,
#                   C timing: pcs.eval.replay)
#   <lib>_fuzz      seeded random/adversarial driver of the contract (ctest <lib>_fuzz_smoke;
#                   .ci/sanitize runs it under ASan + UBSan)
#   <lib>_memcheck  >= 200-step closed loop for valgrind memcheck
#   <lib>_noalloc   the same with an interposed allocator: fails if pcs_step allocates
#                   (not with PCS_SANITIZE)
if(PCS_SANITIZE)
  add_compile_options(${PCS_SAN_FLAGS})
  add_link_options(${PCS_SAN_FLAGS})
endif()
foreach(lib pcs_sqp pcs_sqp_float pcs_ipopt)
  if(NOT TARGET ${lib})
    continue()
  endif()
  foreach(prog replay fuzz memcheck)
    add_executable(${lib}_${prog} pcs_${prog}.c)
    target_compile_options(${lib}_${prog} PRIVATE ${PCS_WARNINGS})
    target_link_libraries(${lib}_${prog} PRIVATE ${lib} m)
  endforeach()
  add_test(NAME ${lib}_fuzz_smoke COMMAND ${lib}_fuzz 2000 7)
  if(NOT PCS_SANITIZE)
    add_executable(${lib}_noalloc pcs_memcheck.c pcs_noalloc.c)
    target_compile_definitions(${lib}_noalloc PRIVATE PCS_NOALLOC_CHECK)
    target_compile_options(${lib}_noalloc PRIVATE ${PCS_WARNINGS} -fno-builtin)
    target_link_libraries(${lib}_noalloc PRIVATE ${lib} m)
  endif()
endforeach()
# pcs_kkt_check: the Ipopt backend's dense LDL' (c_generated/src/pcs_kkt.c) on matrices from stdin
# (tests/test_kkt.py); it needs no Ipopt.
add_executable(pcs_kkt_check pcs_kkt_check.c "${PROJECT_SOURCE_DIR}/c_generated/src/pcs_kkt.c")
target_include_directories(pcs_kkt_check PRIVATE "${PROJECT_SOURCE_DIR}/c_generated/src")
target_compile_options(pcs_kkt_check PRIVATE ${PCS_WARNINGS})
target_link_libraries(pcs_kkt_check PRIVATE m)
