# `halfway import` (docs/import.md): model files of every format it reads, written by the test,
# imported and checked against what the files say, rendered, and hostile files refused.
add_test(NAME import COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_import.py
                             $<TARGET_FILE:halfway>)
set_tests_properties(import PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 180)

# The command-line tool as a person uses it: files, stdin, exit codes, problem documents,
# several scenes, --version, and --server against a halfwayd it starts on a free port.
add_test(NAME cli COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_cli.py
                          $<TARGET_FILE:halfway> $<TARGET_FILE:halfwayd>)
set_tests_properties(cli PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 120)
