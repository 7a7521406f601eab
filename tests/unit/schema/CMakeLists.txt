# The JSON Schema and the parser must agree on every corpus scene and on mutants of them.
add_test(NAME scene_schema_agreement
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_schema.py
                 $<TARGET_FILE:halfway>)
set_tests_properties(scene_schema_agreement PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 300)
