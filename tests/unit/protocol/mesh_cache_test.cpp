// The parsed-mesh cache and the parse path that uses it: a hit must give exactly the scene and
// the faults that a plain parse gives; the digest must identify a mesh's canonical form.

#include "mesh_spans.hpp"
#include "test_scenes.hpp"

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/mesh_cache.hpp>
#include <halfway/protocol/parse.hpp>

#include <gtest/gtest.h>

#include <string>

namespace {

namespace protocol = halfway::protocol;
using halfway::test::parse_valid;

// A grid of n x n vertices as explicit-mesh JSON: 2 (n - 1)^2 triangles. n = 60 gives about
// 90 KB, past mesh_cache::min_text_bytes.
std::string grid_mesh(int n, double lift = 0) {
    std::string positions;
    std::string triangles;
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            positions += (positions.empty() ? "" : ",") + std::to_string(j * 0.01) + "," +
                         std::to_string(i * 0.01) + "," + std::to_string(lift + 0.001 * (i ^ j));
        }
    }
    for (int i = 0; i + 1 < n; ++i) {
        for (int j = 0; j + 1 < n; ++j) {
            const int a = i * n + j;
            triangles += (triangles.empty() ? "" : ",") + std::to_string(a) + "," +
                         std::to_string(a + 1) + "," + std::to_string(a + n + 1) + "," +
                         std::to_string(a) + "," + std::to_string(a + n + 1) + "," +
                         std::to_string(a + n);
        }
    }
    return R"({"positions": [)" + positions + R"(], "triangles": [)" + triangles + "]}";
}

std::string scene_with_mesh(const std::string& mesh, double light_x,
                            const std::string& extra = "") {
    return R"({"lights": [{"position": [)" + std::to_string(light_x) + R"(, 2, 3, 1]}],)" + extra +
           R"( "objects": [{"mesh": {"sphere": {}}}, {"mesh": )" + mesh +
           R"(, "material": {"shininess": 5}}]})";
}

TEST(MeshSpans, FindEachObjectsMeshValue) {
    const std::string text =
        R"({"image": {"width": 8}, "objects": [{"material": {"x": "]}"}, "mesh": {"sphere": {}}},)"
        R"( 7, {"mesh" : [1, "\"]", {"a": [2]}] }], "lights": []})";
    const auto spans = protocol::find_mesh_spans(text);
    ASSERT_EQ(spans.size(), 2u);
    EXPECT_EQ(spans[0].object, 0u);
    EXPECT_EQ(text.substr(spans[0].begin, spans[0].end - spans[0].begin), R"({"sphere": {}})");
    EXPECT_EQ(spans[1].object, 2u);
    EXPECT_EQ(text.substr(spans[1].begin, spans[1].end - spans[1].begin),
              R"([1, "\"]", {"a": [2]}])");
}

TEST(MeshSpans, GiveUpOnTextThatIsNotShapedLikeAScene) {
    for (const char* text :
         {"", "[]", "{", R"({"objects": [{"mesh": {}}])", R"({"objects": [{"mesh": "x)",
          R"({"objects": [{"mesh": 1, "mesh": 2}]})", R"({"objects": [], "objects": []})",
          R"({"objects": [{"mesh": {"a": [1, 2}}]})"}) {
        // The last one: brackets are not matched by kind; whatever comes back, the parse that
        // follows decides. Here the scan runs off the end.
        EXPECT_TRUE(protocol::find_mesh_spans(text).empty()) << text;
    }
    // Nested "objects" keys are not the scene's.
    EXPECT_TRUE(protocol::find_mesh_spans(R"({"materials": {"objects": [{"mesh": 1}]}})").empty());
}

TEST(MeshDigest, IsTheCanonicalFormsIdentity) {
    const auto digest_of = [](const std::string& mesh) {
        const auto s = parse_valid(R"({"objects": [{"mesh": )" + mesh + "}]}");
        return protocol::mesh_digest(std::get<protocol::explicit_mesh>(s.objects[0].shape));
    };
    const std::string quad = R"({"positions": [0,0,0, 1,0,0, 1,1,0, 0,1,0], )";
    const std::string as_triangles = digest_of(quad + R"("triangles": [0,1,2, 0,2,3]})");
    EXPECT_EQ(as_triangles.size(), 64u);
    EXPECT_EQ(digest_of(quad + R"("faces": [[0,1,2],[0,2,3]]})"), as_triangles);
    EXPECT_EQ(
        digest_of(R"({"positions": [-0.0,0,0, 1,0,0, 1,1,0, 0,1,0], "triangles": [0,1,2, 0,2,3]})"),
        as_triangles);
    EXPECT_EQ(
        digest_of(
            R"({"positions": [0,0,0, 1e0,0,0, 1,1,0, 0,1,0], "normals_mode": "smooth", "triangles": [0,1,2, 0,2,3]})"),
        as_triangles);
    EXPECT_NE(digest_of(quad + R"("faces": [[0,1,2,3]]})"), as_triangles);
    EXPECT_NE(digest_of(quad + R"("triangles": [0,2,3, 0,1,2]})"), as_triangles);
    EXPECT_NE(digest_of(quad + R"("triangles": [0,1,2, 0,2,3], "normals_mode": "flat"})"),
              as_triangles);
    EXPECT_NE(
        digest_of(
            R"({"positions": [0,0,0, 1,0,0, 1,1,0, 0,1,1e-300], "triangles": [0,1,2, 0,2,3]})"),
        as_triangles);
    EXPECT_NE(digest_of(quad +
                        R"("triangles": [0,1,2, 0,2,3], "normals": [0,0,1, 0,0,1, 0,0,1, 0,0,1]})"),
              as_triangles);
}

TEST(MeshDigest, ContentHashFollowsTheCanonicalText) {
    // Meshes in the hash by digest: spelling still does not matter, content still does.
    const std::string mesh = grid_mesh(8);
    const auto a = parse_valid(scene_with_mesh(mesh, 1));
    std::string respelled = mesh;
    respelled.insert(1, "\n ");
    const auto b = parse_valid(scene_with_mesh(respelled, 1));
    EXPECT_EQ(protocol::content_hash(a), protocol::content_hash(b));
    EXPECT_NE(protocol::content_hash(parse_valid(scene_with_mesh(grid_mesh(8, 0.5), 1))),
              protocol::content_hash(a));
    EXPECT_NE(protocol::content_hash(parse_valid(scene_with_mesh(mesh, 1.5))),
              protocol::content_hash(a));
}

TEST(MeshCache, ALightOnlyChangeTakesTheMeshAndGivesThePlainParsesScene) {
    protocol::mesh_cache cache(1 << 26);
    const std::string mesh = grid_mesh(60);
    ASSERT_GE(mesh.size(), protocol::mesh_cache::min_text_bytes);
    const std::string first = scene_with_mesh(mesh, 1);
    const std::string second = scene_with_mesh(mesh, -2);
    const auto a = protocol::parse_scene(first, {}, &cache);
    ASSERT_TRUE(a.value);
    EXPECT_EQ(cache.size(), 1u); // the mesh; the sphere's text is far too small to keep
    EXPECT_EQ(cache.hits(), 0u);
    const auto b = protocol::parse_scene(second, {}, &cache);
    ASSERT_TRUE(b.value);
    EXPECT_EQ(cache.hits(), 1u);
    EXPECT_EQ(protocol::canonical_text(*b.value), protocol::canonical_text(parse_valid(second)));
    EXPECT_EQ(protocol::content_hash(*b.value), protocol::content_hash(parse_valid(second)));
    const auto& shape = std::get<protocol::explicit_mesh>(b.value->objects[1].shape);
    EXPECT_EQ(shape.digest, protocol::mesh_digest(std::get<protocol::explicit_mesh>(
                                parse_valid(second).objects[1].shape)));
    EXPECT_GT(cache.bytes(), mesh.size());
}

TEST(MeshCache, AFaultElsewhereIsReportedAsThePlainParseReportsIt) {
    protocol::mesh_cache cache(1 << 26);
    const std::string mesh = grid_mesh(60);
    ASSERT_TRUE(protocol::parse_scene(scene_with_mesh(mesh, 1), {}, &cache).value);
    for (const std::string& bad :
         {scene_with_mesh(mesh, 1, R"( "ambient": "dark",)"),
          scene_with_mesh(mesh, 1) + "\n  x", // a syntax error after the mesh: line and column
          scene_with_mesh(mesh, 1, R"( "lights": [],)")}) { // a duplicate key
        const auto cached = protocol::parse_scene(bad, {}, &cache);
        const auto plain = protocol::parse_scene(bad);
        ASSERT_FALSE(cached.value);
        ASSERT_EQ(cached.faults.size(), plain.faults.size());
        for (std::size_t i = 0; i < plain.faults.size(); ++i) {
            EXPECT_EQ(cached.faults[i].code, plain.faults[i].code);
            EXPECT_EQ(cached.faults[i].pointer, plain.faults[i].pointer);
            EXPECT_EQ(cached.faults[i].detail, plain.faults[i].detail);
        }
    }
}

TEST(MeshCache, KeysOnTheExactTextAndTheFaceLimit) {
    protocol::mesh_cache cache(1 << 26);
    const std::string mesh = grid_mesh(60);
    ASSERT_TRUE(protocol::parse_scene(scene_with_mesh(mesh, 1), {}, &cache).value);
    // The same numbers spelled otherwise: a miss (and a second entry), still the same scene.
    std::string respelled = mesh;
    respelled.insert(1, " ");
    const auto other = protocol::parse_scene(scene_with_mesh(respelled, 1), {}, &cache);
    ASSERT_TRUE(other.value);
    EXPECT_EQ(cache.hits(), 0u);
    EXPECT_EQ(cache.size(), 2u);
    EXPECT_EQ(protocol::content_hash(*other.value),
              protocol::content_hash(parse_valid(scene_with_mesh(mesh, 1))));
    // Another max_face_vertices: validated again.
    protocol::limits tighter;
    tighter.max_face_vertices = 3;
    ASSERT_TRUE(protocol::parse_scene(scene_with_mesh(mesh, 1), tighter, &cache).value);
    EXPECT_EQ(cache.hits(), 0u);
}

TEST(MeshCache, EvictsTheLeastRecentlyUsedWithinItsBudget) {
    const std::string a = grid_mesh(60, 0);
    const std::string b = grid_mesh(60, 1);
    const std::string c = grid_mesh(60, 2);
    const auto entry_bytes = [](const std::string& mesh) {
        const auto s = parse_valid(scene_with_mesh(mesh, 1));
        auto shape = std::get<protocol::explicit_mesh>(s.objects[1].shape);
        shape.digest = protocol::mesh_digest(shape);
        return protocol::mesh_cache::charge(mesh, shape);
    };
    // Room for two.
    protocol::mesh_cache cache(entry_bytes(a) + entry_bytes(b) + entry_bytes(c) / 2);
    ASSERT_TRUE(protocol::parse_scene(scene_with_mesh(a, 1), {}, &cache).value);
    ASSERT_TRUE(protocol::parse_scene(scene_with_mesh(b, 1), {}, &cache).value);
    ASSERT_TRUE(protocol::parse_scene(scene_with_mesh(a, 2), {}, &cache).value); // a: used
    ASSERT_TRUE(protocol::parse_scene(scene_with_mesh(c, 1), {}, &cache).value); // evicts b
    EXPECT_EQ(cache.size(), 2u);
    EXPECT_EQ(cache.bytes(), entry_bytes(a) + entry_bytes(c));
    const auto hits = cache.hits();
    ASSERT_TRUE(protocol::parse_scene(scene_with_mesh(a, 3), {}, &cache).value);
    ASSERT_TRUE(protocol::parse_scene(scene_with_mesh(c, 3), {}, &cache).value);
    EXPECT_EQ(cache.hits(), hits + 2);
    ASSERT_TRUE(protocol::parse_scene(scene_with_mesh(b, 3), {}, &cache).value);
    EXPECT_EQ(cache.hits(), hits + 2); // b was gone

    protocol::mesh_cache off(0);
    ASSERT_TRUE(protocol::parse_scene(scene_with_mesh(a, 1), {}, &off).value);
    EXPECT_EQ(off.size(), 0u);
    EXPECT_EQ(off.bytes(), 0u);
}

} // namespace
