# c_harness/arm/arm-none-eabi.cmake - CMake toolchain file for the Cortex-M4F (bare metal,
# arm-none-eabi-gcc + newlib): the Makefile's ARM flags. Use it for the libraries of any robot:
#
#   cmake -S c_harness -B build-arm -DCMAKE_TOOLCHAIN_FILE=c_harness/arm/arm-none-eabi.cmake \
#         -DCMAKE_BUILD_TYPE=MinSizeRel -DCOBOT_FLOAT=ON
#   cmake --build build-arm --target cobot_size        # arm-none-eabi-size of cobot::<robot> and cobot::ctrl
#
# or for a generated folder alone (cmake -S generated/<robot> ... -DCMAKE_TOOLCHAIN_FILE=...).
# The compiler is found on PATH, or under COBOT_ARM_TOOLCHAIN_DIR (its bin/). Checks compile static
# libraries only (no startup code or linker script needed to configure); programs are linked with
# c_harness/arm/startup.c and mps2_an386.ld by c_harness/CMakeLists.txt (-DCOBOT_BUILD_DEMOS=ON).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(COBOT_ARM_TOOLCHAIN_DIR "" CACHE PATH "arm-none-eabi toolchain root (empty: the compiler on PATH)")
if(COBOT_ARM_TOOLCHAIN_DIR)
  set(CMAKE_C_COMPILER "${COBOT_ARM_TOOLCHAIN_DIR}/bin/arm-none-eabi-gcc")
else()
  set(CMAKE_C_COMPILER arm-none-eabi-gcc)
endif()
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# Cortex-M4 with the single-precision FPU, hard-float ABI; sections per function and object so that
# a firmware's --gc-sections keeps only what it calls; -fno-math-errno: sqrt and fabs become FPU
# instructions (nothing of the generated code reads errno)
set(CMAKE_C_FLAGS_INIT "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -ffunction-sections -fdata-sections -fno-math-errno")

# headers and libraries of the target only; programs (cmake, python) of the host
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
