# The served OpenAPI document under Redocly's linter (this folder's package-lock.json; run.sh
# test runs `npm ci` here). Skipped, saying so, only where node_modules is absent.
add_executable(dump_openapi dump_openapi.cpp)
target_link_libraries(dump_openapi PRIVATE halfway::server)
halfway_target_defaults(dump_openapi)
add_dependencies(halfway_unit_tests dump_openapi)
add_test(NAME openapi_lint
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_openapi.py
                 $<TARGET_FILE:dump_openapi>)
set_tests_properties(openapi_lint PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 120 SKIP_RETURN_CODE 77)
