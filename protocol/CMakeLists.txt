# protocol: scene types, parsing, validation, limits, error codes, canonical form and hash.
# Pure C++ with nlohmann-json and GLM; no GL, no sockets (the link line keeps it that way).
add_library(halfway_protocol
    src/canonical.cpp
    src/error_code.cpp
    src/fault.cpp
    src/json_path.cpp
    src/limits.cpp
    src/mesh_cache.cpp
    src/mesh_size.cpp
    src/mesh_store.cpp
    src/mesh_spans.cpp
    src/nearest_name.cpp
    src/parse_scene.cpp
    src/sax_dom_builder.cpp
    src/sha256.cpp
    src/transform.cpp
    ${PROJECT_BINARY_DIR}/generated/build_version.cpp
)
add_library(halfway::protocol ALIAS halfway_protocol)
target_include_directories(halfway_protocol PUBLIC include PRIVATE src)
target_link_libraries(halfway_protocol PUBLIC nlohmann_json::nlohmann_json glm::glm)
halfway_target_defaults(halfway_protocol)
halfway_embed(TARGET halfway_protocol NAMESPACE halfway::protocol SYMBOL default_scene_json
              FILE default_scene.json)
halfway_embed(TARGET halfway_protocol NAMESPACE halfway::protocol SYMBOL scene_schema_json
              FILE scene.schema.json)
