# The wire contract is docs/protocol.md: no tracked file refers to its old home outside the
# repository, and every "docs/protocol.md section N" citation names a section it has.
add_test(NAME docs_citations
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_docs.py ${PROJECT_SOURCE_DIR})
set_tests_properties(docs_citations PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 60)
