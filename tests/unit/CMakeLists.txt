halfway_add_gtest(protocol_test TIER unit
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
# The render cost model; S1-S4 come from the benchmarks' definitions (bench/standard_scenes.hpp).
halfway_add_gtest(render_cost_test TIER unit SOURCES render_cost_test.cpp LIBS halfway::renderer)
target_include_directories(render_cost_test PRIVATE ${PROJECT_SOURCE_DIR}/bench)
# renderer/geometry/draw_rules.hpp: the face-culling and depth rules, on the meshes build_mesh makes; no GL.
halfway_add_gtest(draw_rules_test TIER unit SOURCES draw_rules_test.cpp LIBS halfway::renderer)
# The PNG writer (renderer/src/encoding/png_writer.hpp) and renderer::encode's PNG against
# tests/support's independent decoder and OpenImageIO's; no GL.
halfway_add_gtest(png_writer_test TIER unit SOURCES png_writer_test.cpp
    LIBS halfway::renderer halfway_test_support PkgConfig::OpenImageIO)
target_include_directories(png_writer_test PRIVATE ${PROJECT_SOURCE_DIR}/renderer/src)
# renderer::encode's JPEG and WebP, decoded with OpenImageIO; no GL.
halfway_add_gtest(lossy_encode_test TIER unit SOURCES lossy_encode_test.cpp
    LIBS halfway::renderer PkgConfig::OpenImageIO PkgConfig::libwebp)
add_subdirectory(geometry)
add_subdirectory(reference)
add_subdirectory(server)
