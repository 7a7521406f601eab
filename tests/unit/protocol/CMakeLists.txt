# protocol/: the scene parser, canonical form and hash, limits, meshes by reference, the
# byte-budget LRU of every cache, the mesh cache's structural scan and the tessellation counts the limits are checked against.
halfway_add_gtest(protocol_test
    SOURCES
        byte_budget_lru_test.cpp
        canonical_test.cpp
        error_code_test.cpp
        invalid_corpus_test.cpp
        limits_test.cpp
        mesh_cache_test.cpp
        mesh_reference_test.cpp
        mesh_store_test.cpp
        nearest_name_test.cpp
        parse_scene_test.cpp
        robustness_test.cpp
        sha256_test.cpp
        tessellation_count_test.cpp
        transform_test.cpp
    LIBS halfway::protocol)
# mesh_cache_test looks at the structural scan behind the cache (protocol/src/mesh_spans.hpp).
target_include_directories(protocol_test PRIVATE ${PROJECT_SOURCE_DIR}/protocol/src)
