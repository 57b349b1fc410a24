# c_harness/CMakeLists.txt - the host build of the C harness with CMake.
#
#   cmake -S c_harness -B build-cmake -DCMAKE_BUILD_TYPE=Release && cmake --build build-cmake
#
# Targets:
#   cobot_generated  static library of every generated function of the robot (generated/<robot>/*.c):
#                    link it and include <robot>.h to call any of them
#   cobot_ctrl       the control library (path + IK step + integration + computed torque), on top of
#                    the generated ik_step, ik_step_rate and computed_torque
#   cobot_sim        the simulated plant (generated plant_rk4 and fk)
#   cobot_loop       the host loop program (the Makefile's build/host/loop)
#   cobot_fuzz, cobot_bench
# Options: COBOT_ROBOT (cobot7), COBOT_FLOAT (casadi_real = float), COBOT_SCENARIO (scenario source).
cmake_minimum_required(VERSION 3.13)
project(cobot_c_harness C)

set(COBOT_ROBOT "cobot7" CACHE STRING "robot whose generated code is used (generated/<robot>/)")
option(COBOT_FLOAT "build with casadi_real = float" OFF)
set(COBOT_SCENARIO "${CMAKE_CURRENT_SOURCE_DIR}/scenario_${COBOT_ROBOT}.c" CACHE FILEPATH
    "scenario source with the default parameters and paths")

string(TOUPPER "${COBOT_ROBOT}" COBOT_ROBOT_UPPER)
set(GEN_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../generated/${COBOT_ROBOT}")
if(NOT EXISTS "${GEN_DIR}/${COBOT_ROBOT}.h")
  message(FATAL_ERROR "no generated code for ${COBOT_ROBOT} in ${GEN_DIR} (run python -m gen)")
endif()

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_C_FLAGS_RELEASE "-O2")  # the Makefile's and the Python side's -O2, without -DNDEBUG noise
add_compile_options(-Wall -Wextra -Wpedantic -Werror -ffp-contract=off)

set(COBOT_DEFS COBOT_ROBOT=${COBOT_ROBOT} COBOT_ROBOT_UPPER=${COBOT_ROBOT_UPPER})
set(COBOT_FLOAT_OPTS)
if(COBOT_FLOAT)
  list(APPEND COBOT_DEFS casadi_real=float COBOT_FLOAT_OUTPUT)
  set(COBOT_FLOAT_OPTS -fsingle-precision-constant -include "${CMAKE_CURRENT_SOURCE_DIR}/cobot_float_math.h")
endif()

find_library(MATH_LIBRARY m)

file(GLOB GEN_SOURCES "${GEN_DIR}/${COBOT_ROBOT}_*.c")
add_library(cobot_generated STATIC ${GEN_SOURCES})
target_include_directories(cobot_generated PUBLIC "${GEN_DIR}")
target_compile_definitions(cobot_generated PUBLIC ${COBOT_DEFS})
target_compile_options(cobot_generated PUBLIC ${COBOT_FLOAT_OPTS})
if(MATH_LIBRARY)
  target_link_libraries(cobot_generated PUBLIC ${MATH_LIBRARY})
endif()

add_library(cobot_ctrl STATIC cobot_path.c cobot_ctrl.c)
target_include_directories(cobot_ctrl PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(cobot_ctrl PUBLIC cobot_generated)

add_library(cobot_sim STATIC cobot_sim.c)
target_link_libraries(cobot_sim PUBLIC cobot_ctrl)

add_library(cobot_scenario STATIC "${COBOT_SCENARIO}")
target_link_libraries(cobot_scenario PUBLIC cobot_ctrl)

add_executable(cobot_loop loop_main.c)
target_link_libraries(cobot_loop PRIVATE cobot_sim cobot_scenario)

add_executable(cobot_fuzz fuzz_step.c)
target_link_libraries(cobot_fuzz PRIVATE cobot_scenario)

add_executable(cobot_bench bench_tick.c)
target_link_libraries(cobot_bench PRIVATE cobot_scenario)
