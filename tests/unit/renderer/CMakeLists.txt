# renderer/ without a GL context (the renderer's GL tests are tests/gl/).
# The render cost model; S1-S4 come from the benchmarks' definitions (bench/standard_scenes.hpp).
halfway_add_gtest(render_cost_test SOURCES render_cost_test.cpp LIBS halfway::renderer)
target_include_directories(render_cost_test PRIVATE ${PROJECT_SOURCE_DIR}/bench)
# renderer/draw_rules.hpp: the face-culling and depth rules, on the meshes build_mesh makes; no GL.
halfway_add_gtest(draw_rules_test SOURCES draw_rules_test.cpp LIBS halfway::renderer)
# The PNG writer (renderer/src/encoding/png_writer.hpp) and renderer::encode's PNG against
# tests/support's independent decoder and OpenImageIO's; no GL.
halfway_add_gtest(png_writer_test SOURCES png_writer_test.cpp
    LIBS halfway::renderer halfway_test_support PkgConfig::OpenImageIO)
target_include_directories(png_writer_test PRIVATE ${PROJECT_SOURCE_DIR}/renderer/src)
# renderer::encode's JPEG and WebP, decoded with OpenImageIO; no GL.
halfway_add_gtest(lossy_encode_test SOURCES lossy_encode_test.cpp
    LIBS halfway::renderer PkgConfig::OpenImageIO PkgConfig::libwebp)
add_subdirectory(geometry)
