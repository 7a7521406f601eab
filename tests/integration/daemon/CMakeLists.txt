# The daemon as a client sees it: halfwayd on an ephemeral port, every endpoint and status of
# docs/protocol.md, SIGTERM drain, concurrent clients against `halfway render` bytes.
add_test(NAME daemon
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_daemon.py
                 $<TARGET_FILE:halfwayd> $<TARGET_FILE:halfway>)
# ThreadSanitizer makes halfwayd and llvmpipe several times slower: that build's run gets more
# time (HALFWAY_SANITIZE=thread, build-tsan); no check in it is loosened.
if(halfway_sanitize STREQUAL "thread") # lower-cased in cmake/halfway_warnings.cmake
    set(halfway_daemon_test_timeout 1200)
else()
    set(halfway_daemon_test_timeout 300)
endif()
# A sanitizer replaces malloc, and the daemon then reports no glibc heap figures on /metrics.
if(halfway_sanitize_flags)
    set(halfway_daemon_allocator sanitizer)
else()
    set(halfway_daemon_allocator glibc)
endif()
set_tests_properties(daemon PROPERTIES LABELS ${halfway_test_tier} TIMEOUT ${halfway_daemon_test_timeout}
                     ENVIRONMENT HALFWAY_TEST_ALLOCATOR=${halfway_daemon_allocator})

