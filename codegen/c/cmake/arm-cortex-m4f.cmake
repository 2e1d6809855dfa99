# arm-cortex-m4f.cmake - CMake toolchain file: Cortex-M4F, hardware single-precision FPU, bare metal
# (Debian's gcc-arm-none-eabi and libnewlib-arm-none-eabi). Use with the float SQP backend:
#   cmake -S c_generated -B build/m4f -DCMAKE_TOOLCHAIN_FILE=cmake/arm-cortex-m4f.cmake \
#         -DPCS_BUILD_IPOPT=OFF -DPCS_BUILD_FMU=OFF -DPCS_BUILD_SHARED=OFF
#   cmake --build build/m4f --target pcs_sqp_float_static
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
# the initial flags (a -DCMAKE_C_FLAGS given on the command line replaces them: repeat the CPU flags there)
set(CMAKE_C_FLAGS_INIT "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -ffunction-sections -fdata-sections")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
