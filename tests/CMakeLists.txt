find_package(GTest REQUIRED)
include(GoogleTest)
set(halfway_tests_dir "${CMAKE_CURRENT_SOURCE_DIR}")

# halfway_add_gtest(name TIER unit|gl|integration SOURCES ... LIBS ...)
# Every test carries its tier as a CTest label: `ctest -L unit` runs the no-GL tier, and
# `cmake --build DIR --target halfway_unit_tests` builds just what it runs (with the tool its
# script tests take), as the sanitizer build of run.sh does.
add_custom_target(halfway_unit_tests)
add_dependencies(halfway_unit_tests halfway)
function(halfway_add_gtest name)
    cmake_parse_arguments(arg "" "TIER" "SOURCES;LIBS" ${ARGN})
    add_executable(${name} ${arg_SOURCES})
    target_link_libraries(${name} PRIVATE ${arg_LIBS} GTest::gtest GTest::gtest_main)
    target_compile_definitions(${name} PRIVATE
        HALFWAY_TEST_DATA_DIR="${halfway_tests_dir}/data"
        HALFWAY_SOURCE_DIR="${halfway_tests_dir}/..")
    halfway_target_defaults(${name})
    gtest_discover_tests(${name} PROPERTIES LABELS ${arg_TIER} DISCOVERY_TIMEOUT 60)
    if(arg_TIER STREQUAL "unit")
        add_dependencies(halfway_unit_tests ${name})
    endif()
endfunction()

add_subdirectory(support)
add_subdirectory(unit)

# Script tiers run with Debian's python3 (/usr/bin/python3), the one python3-jsonschema serves;
# a python3 earlier on PATH (pyenv, venvs) may not have it.
set(HALFWAY_PYTHON /usr/bin/python3 CACHE FILEPATH "python3 with Debian's python3-* packages")

# The JSON Schema and the parser must agree on every corpus scene and on mutants of them.
add_test(NAME scene_schema_agreement
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/schema/check_schema.py
                 $<TARGET_FILE:halfway>)
set_tests_properties(scene_schema_agreement PROPERTIES LABELS unit TIMEOUT 300)

# `halfway import` (docs/import.md): model files of every format it reads, written by the test,
# imported and checked against what the files say, rendered, and hostile files refused.
add_test(NAME import COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_import.py
                             $<TARGET_FILE:halfway>)
set_tests_properties(import PROPERTIES LABELS integration TIMEOUT 180)

# The wire contract is docs/protocol.md: no tracked file refers to its old home outside the
# repository, and every "docs/protocol.md section N" citation names a section it has.
add_test(NAME docs_citations
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_docs.py
                 ${CMAKE_CURRENT_SOURCE_DIR}/..)
set_tests_properties(docs_citations PROPERTIES LABELS unit TIMEOUT 60)

# The command-line tool as a person uses it: files, stdin, exit codes, problem documents,
# several scenes, --version, and --server against a halfwayd it starts on a free port.
add_test(NAME cli COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_cli.py
                          $<TARGET_FILE:halfway> $<TARGET_FILE:halfwayd>)
set_tests_properties(cli PROPERTIES LABELS integration TIMEOUT 120)

# The gallery (examples/, docs/gallery.md) and the tutorial (examples/tutorial/,
# docs/tutorial.md): every example rendered again through halfwayd and compared with its
# committed PNG within the tolerance stated in the script; a mismatch leaves
# expected | rendered | difference images in examples_diff/ of this build folder.
add_test(NAME examples
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/examples/check_examples.py
                 $<TARGET_FILE:halfwayd> ${CMAKE_CURRENT_BINARY_DIR}/examples_diff)
set_tests_properties(examples PROPERTIES LABELS integration TIMEOUT 120)

# Pixels unchanged (issue 16): the corpus, the gallery, the tutorial, the accuracy suite's hard
# cases and S1-S4 rendered by `halfway render` decode to exactly the pixels 89b3fb5 rendered
# (tests/pixel_identity/baseline_89b3fb5.json, its exceptions with their reasons); a mismatch
# leaves this build's render in pixel_identity_diff/ of this build folder.
add_test(NAME pixel_identity
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/pixel_identity/check_pixel_identity.py
                 $<TARGET_FILE:halfway> $<TARGET_FILE:bench_load>
                 ${CMAKE_CURRENT_BINARY_DIR}/pixel_identity_diff)
set_tests_properties(pixel_identity PROPERTIES LABELS integration TIMEOUT 120)

# The fuzz targets' stored corpora replayed as plain tests; libFuzzer builds under HALFWAY_FUZZ.
add_subdirectory(fuzz)
add_subdirectory(gl)
add_subdirectory(integration)
add_subdirectory(browser)
add_subdirectory(openapi)
