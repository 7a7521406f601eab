# The web front-end (clients/web) in Debian's Chromium through playwright-core (npm, this
# folder's package-lock.json; `run.sh test` runs `npm ci` here). Never skipped: without node,
# Chromium or playwright-core the test fails and says which is missing.
# The integration tier, with a label of its own (`ctest -L browser`).
set(halfway_test_tier integration)
find_program(HALFWAY_NODE node)
if(HALFWAY_NODE)
    add_test(NAME browser
             COMMAND ${HALFWAY_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/check_page.mjs
                     $<TARGET_FILE:halfwayd>)
else()
    add_test(NAME browser
             COMMAND ${HALFWAY_PYTHON} -c
                     "import sys; sys.exit('FAIL: node (Debian nodejs) was not found when configuring')")
endif()
# Alone: it checks which frame wins among renders in flight, not to be slowed by another test.
set_tests_properties(browser PROPERTIES LABELS "${halfway_test_tier};browser" TIMEOUT 120 RUN_SERIAL TRUE)
