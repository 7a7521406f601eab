# The daemon as a client sees it: halfwayd on an ephemeral port, every endpoint and status of
# docs/protocol.md, SIGTERM drain, concurrent clients against `halfway render` bytes.
add_test(NAME daemon
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_daemon.py
                 $<TARGET_FILE:halfwayd> $<TARGET_FILE:halfway>)
set_tests_properties(daemon PROPERTIES LABELS integration TIMEOUT 300)
