find_package(GTest REQUIRED)
include(GoogleTest)
set(halfway_tests_dir "${CMAKE_CURRENT_SOURCE_DIR}")

# halfway_add_gtest(name SOURCES ... LIBS ...)
# Every test carries its tier as a CTest label, the halfway_test_tier that its tier folder sets
# once (unit/, gl/, integration/; tests/README.md): `ctest -L unit` runs the no-GL tier, and
# `cmake --build DIR --target halfway_unit_tests` builds just what it runs (with the tool its
# script tests take), as the sanitizer build of run.sh does.
add_custom_target(halfway_unit_tests)
add_dependencies(halfway_unit_tests halfway)
function(halfway_add_gtest name)
    cmake_parse_arguments(arg "" "" "SOURCES;LIBS" ${ARGN})
    if(arg_UNPARSED_ARGUMENTS OR NOT halfway_test_tier)
        message(FATAL_ERROR "halfway_add_gtest(${name}): SOURCES and LIBS only, in a folder that "
                            "sets halfway_test_tier (got ${arg_UNPARSED_ARGUMENTS})")
    endif()
    add_executable(${name} ${arg_SOURCES})
    target_link_libraries(${name} PRIVATE ${arg_LIBS} GTest::gtest GTest::gtest_main)
    target_compile_definitions(${name} PRIVATE
        HALFWAY_TEST_DATA_DIR="${halfway_tests_dir}/data"
        HALFWAY_SOURCE_DIR="${halfway_tests_dir}/..")
    halfway_target_defaults(${name})
    gtest_discover_tests(${name} PROPERTIES LABELS ${halfway_test_tier} DISCOVERY_TIMEOUT 60)
    if(halfway_test_tier STREQUAL "unit")
        add_dependencies(halfway_unit_tests ${name})
    endif()
endfunction()

# Script tests run with Debian's python3 (/usr/bin/python3), the one python3-jsonschema serves;
# a python3 earlier on PATH (pyenv, venvs) may not have it.
set(HALFWAY_PYTHON /usr/bin/python3 CACHE FILEPATH "python3 with Debian's python3-* packages")

# Code the tests share, then one folder per tier (each sets halfway_test_tier once), the fuzz
# targets' corpus replays and the browser test.
add_subdirectory(support)
add_subdirectory(unit)
# The fuzz targets' stored corpora replayed as plain tests; libFuzzer builds under HALFWAY_FUZZ.
add_subdirectory(fuzz)
add_subdirectory(gl)
add_subdirectory(integration)
add_subdirectory(browser)
