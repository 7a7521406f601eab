# The unit tier: no GL context, no daemon process; GoogleTest binaries and the scripts that check
# the documents (the scene schema, the docs, the OpenAPI document) against the code.
set(halfway_test_tier unit)

add_subdirectory(protocol)
add_subdirectory(renderer)
add_subdirectory(reference)
add_subdirectory(server)
add_subdirectory(schema)
add_subdirectory(docs)
add_subdirectory(openapi)
