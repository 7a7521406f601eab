cmake_minimum_required(VERSION 3.25)
project(halfway VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(HALFWAY_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
set(HALFWAY_SANITIZE OFF CACHE STRING
    "Sanitizers: OFF, address (ASan + UBSan; ON is the same) or thread (TSan)")
set_property(CACHE HALFWAY_SANITIZE PROPERTY STRINGS OFF ON address thread)
option(HALFWAY_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; ASan + UBSan)" OFF)
option(HALFWAY_BUILD_TESTS "Build the test suite" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(halfway_warnings)
include(halfway_embed)
include(halfway_version)

find_package(nlohmann_json 3.11 REQUIRED)
find_package(glm REQUIRED)

add_subdirectory(protocol)
add_subdirectory(renderer)
add_subdirectory(server)
add_subdirectory(tools)
add_subdirectory(bench)

if(HALFWAY_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
endif()
