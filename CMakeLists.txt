# hifecap: monocular 3D human performance capture toolchain (C11; C++17 only in libcommon/shim).
cmake_minimum_required(VERSION 3.25)
project(hifecap VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(HFC_WERROR "Treat warnings as errors (CI turns this on)" OFF)
option(HFC_ENABLE_ASAN "Build with AddressSanitizer" OFF)
option(HFC_ENABLE_UBSAN "Build with UndefinedBehaviorSanitizer" OFF)
option(HFC_ENABLE_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(HFC_BUILD_TESTS "Build the test suite" ON)
set(HFC_DATA_DIR "" CACHE PATH "Folder of the shared real test assets (default: ../shared/data beside the checkout)")

if(NOT HFC_DATA_DIR)
  get_filename_component(_hfc_guess "${CMAKE_SOURCE_DIR}/../shared/data" ABSOLUTE)
  if(EXISTS "${_hfc_guess}/README.md")
    set(HFC_DATA_DIR "${_hfc_guess}" CACHE PATH "" FORCE)
  endif()
endif()
if(HFC_DATA_DIR)
  message(STATUS "hifecap: real test data in ${HFC_DATA_DIR}")
else()
  message(STATUS "hifecap: no ../shared/data found; tests on real data will be skipped")
endif()

# POSIX.1-2008 plus the BSD/GNU extras (mkdtemp, mkstemps) for every C file.
add_compile_definitions(_DEFAULT_SOURCE _GNU_SOURCE)
include(cmake/hfc_helpers.cmake)

# Warnings for our own code only (the shims include large third-party headers).
# snprintf truncation is checked where it matters, so -Wformat-truncation is noise.
set(HFC_WARN_FLAGS -Wall -Wextra -Wshadow -Wno-unused-parameter)
if(CMAKE_C_COMPILER_ID STREQUAL "GNU")
  list(APPEND HFC_WARN_FLAGS -Wno-format-truncation) # clang has no such warning (and no flag)
endif()
if(HFC_WERROR)
  list(APPEND HFC_WARN_FLAGS -Werror)
endif()

set(HFC_SAN_FLAGS "")
if(HFC_ENABLE_ASAN)
  list(APPEND HFC_SAN_FLAGS -fsanitize=address -fno-omit-frame-pointer)
endif()
if(HFC_ENABLE_UBSAN)
  list(APPEND HFC_SAN_FLAGS -fsanitize=undefined -fno-sanitize-recover=undefined)
endif()
if(HFC_SAN_FLAGS)
  add_compile_options(${HFC_SAN_FLAGS})
  add_link_options(${HFC_SAN_FLAGS})
endif()

# The fuzz build instruments everything it compiles for coverage (fuzzer-no-link) so that
# libFuzzer sees libcommon's branches; only the fuzz_* targets link libFuzzer's main
# (tests/CMakeLists.txt adds -fsanitize=fuzzer to them).
if(HFC_ENABLE_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang" OR NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "HFC_ENABLE_FUZZ needs clang for C and C++ (libFuzzer), but this build "
      "uses ${CMAKE_C_COMPILER_ID} / ${CMAKE_CXX_COMPILER_ID}. Configure a fresh build folder: "
      "CC=clang CXX=clang++ cmake -S . -B build-fuzz -DHFC_ENABLE_FUZZ=ON (or run scripts/fuzz.sh)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(OpenMP REQUIRED COMPONENTS C CXX)
find_package(OpenImageIO CONFIG REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d aruco)
find_package(cJSON CONFIG REQUIRED)
# Optional: data-parallel training (libcommon/nn/hfc_nn_dist.c is a stub without it).
find_package(MPI COMPONENTS C)

enable_testing()
add_subdirectory(libcommon)
add_subdirectory(tools)
add_subdirectory(calib)
if(HFC_BUILD_TESTS OR HFC_ENABLE_FUZZ)
  add_subdirectory(tests)
endif()
