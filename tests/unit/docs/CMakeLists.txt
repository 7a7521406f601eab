# The wire contract is docs/protocol.md: no tracked file refers to its old home outside the
# repository, and every "docs/protocol.md section N" citation names a section it has.
add_test(NAME docs_citations
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_docs.py ${PROJECT_SOURCE_DIR})
set_tests_properties(docs_citations PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 60)

# The rooms of server/ and renderer/ (their READMEs' tables): no include runs up a floor, no
# include circle, every folder a room; and README.md's layout table against the top-level
# folders. The self-test shows each check failing on a tree made to fail it.
add_test(NAME layers
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py ${PROJECT_SOURCE_DIR})
add_test(NAME layers_self_test
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py --self-test)
set_tests_properties(layers layers_self_test PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 60)
