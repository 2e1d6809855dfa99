# bindings/c/CMakeLists.txt - the callback backend (libpcs_callback.so): the step shell of
# c_generated/ around an optimiser supplied at run time (the Python reference, backend
# "casadi" of pcs.bindings).  Desktop only; built from the top-level CMakeLists.txt.
pcs_add_backend(pcs_callback SOURCES "${CMAKE_CURRENT_LIST_DIR}/pcs_callback.c" NO_EXAMPLE)
target_include_directories(pcs_callback_objects PRIVATE "${CMAKE_CURRENT_LIST_DIR}")
target_include_directories(pcs_callback PUBLIC "${CMAKE_CURRENT_LIST_DIR}")
