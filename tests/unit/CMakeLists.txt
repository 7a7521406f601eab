halfway_add_gtest(protocol_test TIER unit
    SOURCES
        canonical_test.cpp
        error_code_test.cpp
        invalid_corpus_test.cpp
        limits_test.cpp
        parse_scene_test.cpp
        robustness_test.cpp
        sha256_test.cpp
        transform_test.cpp
    LIBS halfway::protocol)
add_subdirectory(geometry)
add_subdirectory(reference)
add_subdirectory(server)
