# c_harness/CMakeLists.txt - the C harness with CMake: the control library for any robot, and the
# demo programs. Commands and the full story: docs/cmake.md.
#
#   cmake -S c_harness -B build-cmake && cmake --build build-cmake                   # cobot7, demos
#   cmake -S c_harness -B b -DCOBOT_ROBOT=cobot7_heavy && cmake --build b --target cobot_ctrl
#   cmake -S c_harness -B b-arm -DCMAKE_TOOLCHAIN_FILE=c_harness/arm/arm-none-eabi.cmake \
#         -DCOBOT_FLOAT=ON -DCMAKE_BUILD_TYPE=MinSizeRel && cmake --build b-arm --target cobot_size
#
# Targets:
#   cobot::<robot>  the generated code of the robot (generated/<robot>/CMakeLists.txt): taken from
#                   COBOT_GENERATED_DIR/<robot>/ by add_subdirectory when that folder exists, else
#                   from an installed package by find_package(cobot_<robot>); a parent project may
#                   also define it before add_subdirectory(c_harness)
#   cobot::ctrl     the control library (cobot_path.c + cobot_ctrl.c; target cobot_ctrl, installed
#                   as package cobot_ctrl_<robot> with target cobot::ctrl_<robot>), linking cobot::<robot>
#   cobot_size      arm-none-eabi-size (or size) of both libraries
#   demos (COBOT_BUILD_DEMOS): cobot_sim, cobot_scenario (libraries), cobot_loop, cobot_fuzz,
#                   cobot_bench (programs; with the ARM toolchain file, images for qemu-system-arm)
# Options:
#   COBOT_ROBOT (cobot7), COBOT_GENERATED_DIR (../generated: the folder holding <robot>/),
#   COBOT_FLOAT (OFF: casadi_real = float), COBOT_BUILD_CTRL (ON), COBOT_BUILD_DEMOS (ON only when
#   c_harness is the top-level project and not cross-compiling), COBOT_SCENARIO (scenario source,
#   default scenario_<robot>.c), COBOT_INSTALL (ON), COBOT_WERROR (ON when top-level).
#
# What is PUBLIC (a usage requirement of cobot::ctrl): its include directory, COBOT_ROBOT=<robot>
# and COBOT_ROBOT_UPPER=<ROBOT> (cobot_robot.h, included by cobot_ctrl.h, names the generated
# functions and the index header with them) and, through cobot::<robot>, casadi_real=float in the
# float build. Everything that changes how the harness computes (-ffp-contract=off, and in the
# float build nothing else: see cobot_math.h) is PRIVATE.
cmake_minimum_required(VERSION 3.13)
project(cobot_c_harness VERSION 0.2.0 LANGUAGES C)

# PROJECT_IS_TOP_LEVEL needs CMake 3.21
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  set(_cobot_top ON)
else()
  set(_cobot_top OFF)
endif()
if(_cobot_top AND NOT CMAKE_CROSSCOMPILING)
  set(_cobot_demos_default ON)
else()
  set(_cobot_demos_default OFF)
endif()

# a parent project may set these as normal variables before add_subdirectory(c_harness) (with
# CMake < 3.21 a set(... CACHE ...) would hide them: CMP0126)
if(NOT DEFINED COBOT_ROBOT)
  set(COBOT_ROBOT "cobot7" CACHE STRING "robot whose generated code the harness is built on")
endif()
if(NOT DEFINED COBOT_GENERATED_DIR)
  set(COBOT_GENERATED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../generated" CACHE PATH
      "folder holding <robot>/ (the generated code); without <robot>/ there: find_package(cobot_<robot>)")
endif()
option(COBOT_FLOAT "casadi_real = float (the generated code and the harness)" OFF)
option(COBOT_BUILD_CTRL "the control library cobot::ctrl" ON)
option(COBOT_BUILD_DEMOS "the demo programs (loop, fuzz, bench) and the scenario library" ${_cobot_demos_default})
if(NOT DEFINED COBOT_SCENARIO)
  set(COBOT_SCENARIO "" CACHE FILEPATH "scenario source of the demos (empty: scenario_<robot>.c)")
endif()
option(COBOT_INSTALL "install rules and the cobot_ctrl_<robot> CMake package" ON)
option(COBOT_WERROR "warnings are errors (-Werror)" ${_cobot_top})

if(_cobot_top AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "build type" FORCE)
endif()
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

string(TOUPPER "${COBOT_ROBOT}" COBOT_ROBOT_UPPER)
# the Makefile's strict flags, for this folder and the generated code built below it (not for a
# parent project's targets)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-Wall -Wextra -Wpedantic)
  if(COBOT_WERROR)
    add_compile_options(-Werror)
  endif()
endif()

# --- cobot::<robot>: the generated code --------------------------------------------------------
set(_cobot_gen "${COBOT_GENERATED_DIR}/${COBOT_ROBOT}")
if(TARGET cobot::${COBOT_ROBOT})
  message(STATUS "cobot::${COBOT_ROBOT}: defined by the parent project")
elseif(EXISTS "${_cobot_gen}/CMakeLists.txt")
  message(STATUS "cobot::${COBOT_ROBOT}: ${_cobot_gen} (add_subdirectory)")
  add_subdirectory("${_cobot_gen}" "${CMAKE_CURRENT_BINARY_DIR}/generated/${COBOT_ROBOT}")
elseif(EXISTS "${_cobot_gen}/${COBOT_ROBOT}.h")
  message(FATAL_ERROR "${_cobot_gen} has no CMakeLists.txt (generated before the CMake files were): "
                      "regenerate it (`python -m gen` in the repository, or `cobot-casadi generate ${COBOT_ROBOT} --out DIR`)")
else()
  find_package(cobot_${COBOT_ROBOT} CONFIG)
  if(NOT cobot_${COBOT_ROBOT}_FOUND)
    message(FATAL_ERROR "no generated code for robot '${COBOT_ROBOT}': neither ${_cobot_gen}/ nor an installed "
                        "package cobot_${COBOT_ROBOT} (CMAKE_PREFIX_PATH). Generate it: "
                        "`cobot-casadi generate ROBOT.toml --out DIR`, then -DCOBOT_GENERATED_DIR=DIR")
  endif()
  message(STATUS "cobot::${COBOT_ROBOT}: package ${cobot_${COBOT_ROBOT}_DIR}")
endif()
# the harness and the generated code must agree on casadi_real
get_target_property(_cobot_defs cobot::${COBOT_ROBOT} INTERFACE_COMPILE_DEFINITIONS)
if(_cobot_defs MATCHES "casadi_real=float")
  set(_cobot_lib_float ON)
else()
  set(_cobot_lib_float OFF)
endif()
if(COBOT_FLOAT)
  set(_cobot_float ON)
else()
  set(_cobot_float OFF)
endif()
if(NOT _cobot_lib_float STREQUAL _cobot_float)
  message(FATAL_ERROR "cobot::${COBOT_ROBOT} is built with casadi_real = ${_cobot_defs} (float: ${_cobot_lib_float}) "
                      "but COBOT_FLOAT is ${_cobot_float}: use the same COBOT_FLOAT for both")
endif()

# compile settings of every harness target: C99, no FMA contraction (bit-identity with the
# Makefile build and the Python side); PRIVATE. The float build needs nothing more than
# casadi_real=float (from cobot::<robot>): the harness and the generated code write their constants
# as (casadi_real)... and call math.h through their own float/double wrappers (cobot_math.h).
function(cobot_harness_settings target)
  set_target_properties(${target} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -ffp-contract=off)
  endif()
endfunction()

# --- cobot::ctrl: the control library ----------------------------------------------------------
# the headers a user of cobot_ctrl.h needs (cobot_ctrl.h and what it includes)
set(COBOT_CTRL_HEADERS cobot_ctrl.h cobot_path.h cobot_robot.h cobot_status.h)
if(COBOT_BUILD_CTRL OR COBOT_BUILD_DEMOS)
  add_library(cobot_ctrl STATIC cobot_path.c cobot_ctrl.c)
  add_library(cobot::ctrl ALIAS cobot_ctrl)
  add_library(cobot::ctrl_${COBOT_ROBOT} ALIAS cobot_ctrl)
  set_target_properties(cobot_ctrl PROPERTIES OUTPUT_NAME cobot_ctrl_${COBOT_ROBOT} EXPORT_NAME ctrl_${COBOT_ROBOT})
  cobot_harness_settings(cobot_ctrl)
  target_include_directories(cobot_ctrl PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/cobot/ctrl_${COBOT_ROBOT}>)
  target_compile_definitions(cobot_ctrl PUBLIC COBOT_ROBOT=${COBOT_ROBOT} COBOT_ROBOT_UPPER=${COBOT_ROBOT_UPPER})
  target_link_libraries(cobot_ctrl PUBLIC cobot::${COBOT_ROBOT})
  if(NOT MSVC)
    target_link_libraries(cobot_ctrl PRIVATE m)
  endif()

  set(_cobot_ctrl_pkg cobot_ctrl_${COBOT_ROBOT})
  set(_cobot_ctrl_cmake_dir "${CMAKE_INSTALL_LIBDIR}/cmake/${_cobot_ctrl_pkg}")
  configure_package_config_file(cmake/cobot_ctrlConfig.cmake.in
    "${CMAKE_CURRENT_BINARY_DIR}/${_cobot_ctrl_pkg}Config.cmake"
    INSTALL_DESTINATION "${_cobot_ctrl_cmake_dir}")
  write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/${_cobot_ctrl_pkg}ConfigVersion.cmake"
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  if(COBOT_INSTALL)
    install(TARGETS cobot_ctrl EXPORT ${_cobot_ctrl_pkg}Targets ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}")
    install(FILES ${COBOT_CTRL_HEADERS} DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/cobot/ctrl_${COBOT_ROBOT}")
    install(EXPORT ${_cobot_ctrl_pkg}Targets NAMESPACE cobot:: DESTINATION "${_cobot_ctrl_cmake_dir}")
    install(FILES "${CMAKE_CURRENT_BINARY_DIR}/${_cobot_ctrl_pkg}Config.cmake"
                  "${CMAKE_CURRENT_BINARY_DIR}/${_cobot_ctrl_pkg}ConfigVersion.cmake"
            DESTINATION "${_cobot_ctrl_cmake_dir}")
    export(EXPORT ${_cobot_ctrl_pkg}Targets NAMESPACE cobot:: FILE "${CMAKE_CURRENT_BINARY_DIR}/${_cobot_ctrl_pkg}Targets.cmake")
  else()
    export(TARGETS cobot_ctrl NAMESPACE cobot:: FILE "${CMAKE_CURRENT_BINARY_DIR}/${_cobot_ctrl_pkg}Targets.cmake")
  endif()
endif()

# --- cobot_size: text/data/bss of the libraries ------------------------------------------------
# binutils' size next to the compiler (arm-none-eabi-gcc -> arm-none-eabi-size), else on PATH
get_filename_component(_cobot_cc_dir "${CMAKE_C_COMPILER}" DIRECTORY)
get_filename_component(_cobot_cc_name "${CMAKE_C_COMPILER}" NAME)
string(REGEX REPLACE "\\.exe$" "" _cobot_size_name "${_cobot_cc_name}")
string(REGEX REPLACE "(gcc|cc|clang)(-[0-9.]+)?$" "size" _cobot_size_name "${_cobot_size_name}")
find_program(COBOT_SIZE_TOOL NAMES "${_cobot_size_name}" size HINTS "${_cobot_cc_dir}" DOC "binutils size")
if(COBOT_SIZE_TOOL)
  set(_cobot_size_libs "$<TARGET_FILE:cobot::${COBOT_ROBOT}>")
  if(TARGET cobot_ctrl)
    list(APPEND _cobot_size_libs "$<TARGET_FILE:cobot_ctrl>")
  endif()
  add_custom_target(cobot_size COMMAND "${COBOT_SIZE_TOOL}" --totals ${_cobot_size_libs}
                    COMMENT "${COBOT_SIZE_TOOL}: the libraries (every object; a firmware links what it calls)" VERBATIM)
  if(TARGET cobot_ctrl)
    add_dependencies(cobot_size cobot_ctrl)
  endif()
  get_target_property(_cobot_gen_imported cobot::${COBOT_ROBOT} IMPORTED)
  if(NOT _cobot_gen_imported)
    get_target_property(_cobot_gen_target cobot::${COBOT_ROBOT} ALIASED_TARGET)
    add_dependencies(cobot_size ${_cobot_gen_target})
  endif()
endif()

# --- the demos ----------------------------------------------------------------------------------
if(COBOT_BUILD_DEMOS)
  if(COBOT_SCENARIO)
    set(_cobot_scenario "${COBOT_SCENARIO}")
  else()
    set(_cobot_scenario "${CMAKE_CURRENT_SOURCE_DIR}/scenario_${COBOT_ROBOT}.c")
  endif()
  if(NOT EXISTS "${_cobot_scenario}")
    message(WARNING "demos skipped: no scenario file ${_cobot_scenario} for robot '${COBOT_ROBOT}' "
                    "(the demos' default parameters and paths). Write it with "
                    "`python -m cobot_casadi.integrations.c_harness scenario --robot ${COBOT_ROBOT}` "
                    "(a robot file: --robot ROBOT.toml) or pass -DCOBOT_SCENARIO=file.c; cobot::ctrl is built regardless")
  else()
    add_library(cobot_sim STATIC cobot_sim.c)
    add_library(cobot_scenario STATIC "${_cobot_scenario}")
    add_executable(cobot_loop loop_main.c)
    add_executable(cobot_fuzz fuzz_step.c)
    add_executable(cobot_bench bench_tick.c)
    target_link_libraries(cobot_sim PUBLIC cobot_ctrl)
    target_link_libraries(cobot_scenario PUBLIC cobot_ctrl)
    target_link_libraries(cobot_loop PRIVATE cobot_sim cobot_scenario)
    target_link_libraries(cobot_fuzz PRIVATE cobot_scenario)
    target_link_libraries(cobot_bench PRIVATE cobot_scenario)
    foreach(t cobot_sim cobot_scenario cobot_loop)
      cobot_harness_settings(${t})
    endforeach()
    cobot_harness_settings(cobot_fuzz)
    cobot_harness_settings(cobot_bench)
    foreach(t cobot_sim cobot_scenario cobot_loop cobot_fuzz cobot_bench)
      if(COBOT_FLOAT)
        target_compile_definitions(${t} PRIVATE COBOT_FLOAT_OUTPUT)  # 9 digits in the CSV
      endif()
    endforeach()
    if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR MATCHES "^arm" AND CMAKE_C_COMPILER_ID STREQUAL "GNU")
      # bare-metal images for qemu-system-arm -machine mps2-an386 (semihosting): the Makefile's
      # startup and linker script (make -C c_harness qemu runs the same program)
      set(_cobot_ld "${CMAKE_CURRENT_SOURCE_DIR}/arm/mps2_an386.ld")
      foreach(t cobot_loop cobot_fuzz cobot_bench)
        target_sources(${t} PRIVATE arm/startup.c)
        target_include_directories(${t} PRIVATE arm)
        set_target_properties(${t} PROPERTIES SUFFIX ".elf" LINK_DEPENDS "${_cobot_ld}")
        target_link_options(${t} PRIVATE -nostartfiles "-T${_cobot_ld}" -Wl,--gc-sections)
        target_link_libraries(${t} PRIVATE c m gcc)
      endforeach()
    endif()
  endif()
endif()
