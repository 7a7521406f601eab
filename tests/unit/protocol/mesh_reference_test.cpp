// Scenes that name an uploaded mesh by reference ({"mesh": {"ref": "sha256:..."}}) and the
// upload's own parser (parse_mesh, POST /v1/meshes): what a reference resolves to, the faults
// and pointers of a bad or unknown one, and the content hash a reference shares with the same
// mesh inline.

#include "test_scenes.hpp"

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/mesh_cache.hpp>
#include <halfway/protocol/mesh_store.hpp>
#include <halfway/protocol/parse.hpp>

#include <gtest/gtest.h>

#include <string>
#include <variant>

namespace {

namespace protocol = halfway::protocol;

constexpr std::string_view quad =
    R"({"positions": [0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0], "faces": [[0, 1, 2, 3]]})";

// The parser's view of a mesh_store, counting what it was asked.
class store_resolver final : public protocol::mesh_resolver {
public:
    explicit store_resolver(protocol::mesh_store& store) : store_(store) {}
    std::shared_ptr<const protocol::explicit_mesh> resolve(std::string_view id) override {
        ++asked;
        return store_.find(id);
    }
    int asked = 0;

private:
    protocol::mesh_store& store_;
};

std::string scene_with(std::string_view mesh_json) {
    return R"({"objects": [{"mesh": {"sphere": {}}}, {"mesh": )" + std::string(mesh_json) +
           R"(, "material": {"diffuse": [1, 0, 0]}}]})";
}

std::string ref_json(std::string_view id) {
    return R"({"ref": ")" + std::string(id) + R"("})";
}

protocol::explicit_mesh uploaded(std::string_view text) {
    auto parsed = protocol::parse_mesh(text, {});
    EXPECT_TRUE(parsed.value.has_value())
        << (parsed.faults.empty() ? "" : parsed.faults.front().detail);
    return parsed.value.value_or(protocol::explicit_mesh{});
}

TEST(MeshReference, ResolvesToTheStoredMeshWithItsDigest) {
    protocol::mesh_store store(1 << 20);
    const auto stored = store.put(uploaded(quad));
    store_resolver resolver(store);
    auto result = protocol::parse_scene(scene_with(ref_json(stored.id)), {}, nullptr, &resolver);
    ASSERT_TRUE(result.value.has_value()) << result.faults.front().detail;
    const auto& shape = std::get<protocol::explicit_mesh>(result.value->objects.at(1).shape);
    EXPECT_EQ(shape.positions, stored.mesh->positions);
    EXPECT_EQ(shape.indices, stored.mesh->indices);
    EXPECT_EQ(shape.face_sizes, (std::vector<std::uint32_t>{4}));
    EXPECT_EQ("sha256:" + shape.digest, stored.id);
    EXPECT_EQ(resolver.asked, 1);
    EXPECT_EQ(store.snapshot().hits, 1u);
}

TEST(MeshReference, HashesAsTheSameMeshInline) {
    protocol::mesh_store store(1 << 20);
    const auto stored = store.put(uploaded(quad));
    store_resolver resolver(store);
    const auto by_ref =
        protocol::parse_scene(scene_with(ref_json(stored.id)), {}, nullptr, &resolver);
    const auto inline_plain = protocol::parse_scene(scene_with(quad), {});
    protocol::mesh_cache cache(1 << 20);
    const auto inline_cached = protocol::parse_scene(scene_with(quad), {}, &cache);
    ASSERT_TRUE(by_ref.value && inline_plain.value && inline_cached.value);
    EXPECT_EQ(protocol::content_hash(*by_ref.value), protocol::content_hash(*inline_plain.value));
    EXPECT_EQ(protocol::content_hash(*by_ref.value), protocol::content_hash(*inline_cached.value));
    // The same mesh spelt otherwise is the same id and the same hash; another mesh is not.
    const auto other = protocol::parse_scene(
        scene_with(
            R"({"positions": [0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0.5], "faces": [[0, 1, 2, 3]]})"),
        {});
    ASSERT_TRUE(other.value);
    EXPECT_NE(protocol::content_hash(*by_ref.value), protocol::content_hash(*other.value));
}

TEST(MeshReference, AnUnknownIdIsUnknownMeshAtTheReference) {
    protocol::mesh_store store(1 << 20);
    store_resolver resolver(store);
    const std::string absent = "sha256:" + std::string(64, 'e');
    const auto result = protocol::parse_scene(scene_with(ref_json(absent)), {}, nullptr, &resolver);
    ASSERT_FALSE(result.value);
    ASSERT_EQ(result.faults.size(), 1u);
    EXPECT_EQ(result.faults[0].code, protocol::error_code::unknown_mesh);
    EXPECT_EQ(result.faults[0].pointer.value_or(""), "/objects/1/mesh/ref");
    EXPECT_NE(result.faults[0].detail.find(absent), std::string::npos);
    EXPECT_NE(result.faults[0].detail.find("/v1/meshes"), std::string::npos);
    EXPECT_EQ(store.snapshot().misses, 1u);
}

TEST(MeshReference, AnErasedOrEvictedMeshIsUnknown) {
    protocol::mesh_store store(1 << 20);
    const auto stored = store.put(uploaded(quad));
    store_resolver resolver(store);
    ASSERT_TRUE(store.erase(stored.id));
    const auto result =
        protocol::parse_scene(scene_with(ref_json(stored.id)), {}, nullptr, &resolver);
    ASSERT_FALSE(result.value);
    EXPECT_EQ(result.faults.at(0).code, protocol::error_code::unknown_mesh);
}

TEST(MeshReference, WithoutAStoreEveryReferenceIsUnknown) {
    // halfway render and validate have no store: the reference cannot be resolved there.
    EXPECT_FAULT(scene_with(ref_json("sha256:" + std::string(64, '0'))), "unknown_mesh",
                 "/objects/1/mesh/ref");
}

TEST(MeshReference, MalformedReferencesAreRefusedWhereTheyAre) {
    EXPECT_FAULT(scene_with(R"({"ref": 12})"), "wrong_type", "/objects/1/mesh/ref");
    EXPECT_FAULT(scene_with(R"({"ref": "sha256:ABC"})"), "invalid_value", "/objects/1/mesh/ref");
    EXPECT_FAULT(scene_with(R"({"ref": "sha256:)" + std::string(64, 'a') + R"(", "sphere": {}})"),
                 "unknown_field", "/objects/1/mesh/sphere");
    // Beside positions, ref is just an unknown field of the explicit mesh.
    EXPECT_FAULT(scene_with(R"({"positions": [0, 0, 0, 1, 0, 0, 0, 1, 0], "triangles": [0, 1, 2],
                               "ref": "x"})"),
                 "unknown_field", "/objects/1/mesh/ref");
}

TEST(MeshReference, TheReferencedMeshCountsTowardsTheSceneTotals) {
    protocol::mesh_store store(1 << 20);
    const auto stored = store.put(uploaded(quad));
    store_resolver resolver(store);
    protocol::limits bounds;
    bounds.max_triangles = 1; // the quad draws 2
    const std::string text = R"({"objects": [{"mesh": )" + ref_json(stored.id) + "}]}";
    const auto result = protocol::parse_scene(text, bounds, nullptr, &resolver);
    ASSERT_FALSE(result.value);
    EXPECT_EQ(result.faults.at(0).code, protocol::error_code::too_large);
    EXPECT_EQ(result.faults.at(0).pointer.value_or(""), "/objects");
}

TEST(MeshUpload, ParsesTheSceneMeshSyntaxWithItsDigest) {
    const auto shape = uploaded(quad);
    EXPECT_EQ(shape.vertex_count(), 4u);
    EXPECT_EQ(shape.digest,
              protocol::mesh_digest(protocol::explicit_mesh{
                  shape.positions, shape.indices, shape.face_sizes, shape.normals, shape.mode}));
    // The same mesh as in a scene.
    const auto in_scene = halfway::test::parse_valid(scene_with(quad));
    ASSERT_EQ(in_scene.objects.size(), 2u);
    EXPECT_EQ(
        protocol::mesh_store::id_of(std::get<protocol::explicit_mesh>(in_scene.objects[1].shape)),
        "sha256:" + shape.digest);
}

TEST(MeshUpload, FaultsPointIntoTheBody) {
    const auto fault_of = [](std::string_view text, const protocol::limits& bounds = {}) {
        auto parsed = protocol::parse_mesh(text, bounds);
        EXPECT_FALSE(parsed.value.has_value()) << text;
        return parsed.faults.empty() ? protocol::fault{protocol::error_code::render_failed, {}, ""}
                                     : parsed.faults.front();
    };
    auto f = fault_of(R"({"positions": [0, 0, 0, 1, 0, 0, 0, "y", 0], "triangles": [0, 1, 2]})");
    EXPECT_EQ(f.code, protocol::error_code::wrong_type);
    EXPECT_EQ(f.pointer.value_or(""), "/positions/7");
    f = fault_of(R"({"positions": [0, 0, 0, 1, 0, 0, 0, 1, 0], "triangles": [0, 1, 3]})");
    EXPECT_EQ(f.code, protocol::error_code::index_out_of_range);
    EXPECT_EQ(f.pointer.value_or(""), "/triangles/2");
    f = fault_of(R"({"sphere": {}})");
    EXPECT_EQ(f.code, protocol::error_code::unknown_field);
    EXPECT_EQ(f.pointer.value_or(""), "/sphere");
    f = fault_of(R"([1, 2, 3])");
    EXPECT_EQ(f.code, protocol::error_code::wrong_type);
    EXPECT_EQ(f.pointer.value_or("(none)"), "");
    f = fault_of(R"({"positions": [0, 0, 0,)");
    EXPECT_EQ(f.code, protocol::error_code::invalid_json);
    protocol::limits few;
    few.max_vertices = 3;
    f = fault_of(quad, few);
    EXPECT_EQ(f.code, protocol::error_code::too_large);
    EXPECT_NE(f.detail.find("max_vertices"), std::string::npos);
    few = {};
    few.max_body_bytes = 10;
    f = fault_of(quad, few);
    EXPECT_EQ(f.code, protocol::error_code::too_large);
    EXPECT_NE(f.detail.find("max_body_bytes"), std::string::npos);
}

} // namespace
