// The store of meshes uploaded once and named by id: ids from the canonical contents, the byte
// budget and its least-recently-used order, the counters its metrics report, and the facts
// GET /v1/meshes/{id} reports.

#include "test_scenes.hpp"

#include <halfway/protocol/mesh_store.hpp>

#include <gtest/gtest.h>

#include <string>
#include <variant>

namespace {

namespace protocol = halfway::protocol;
using halfway::test::parse_valid;

protocol::explicit_mesh mesh_from(const std::string& mesh_json) {
    const auto scene = parse_valid(R"({"objects": [{"mesh": )" + mesh_json + "}]}");
    if (scene.objects.empty()) {
        return {};
    }
    return std::get<protocol::explicit_mesh>(scene.objects[0].shape);
}

// A triangle lifted to z; each lift a different mesh of the same size and charge.
protocol::explicit_mesh triangle(int lift) {
    const std::string z = std::to_string(lift);
    return mesh_from(R"({"positions": [0, 0, )" + z + ", 1, 0, " + z + ", 0, 1, " + z +
                     R"(], "triangles": [0, 1, 2]})");
}

TEST(MeshStore, TheIdIsTheCanonicalContentsWhateverTheSpelling) {
    const auto a = mesh_from(R"({"positions": [0, 0, 0, 1, 0, 0, 0, 1, 0], "faces": [[0, 1, 2]]})");
    const auto b =
        mesh_from(R"({"positions": [0.0, 0e3, -0, 1.0, 0, 0, 0, 1e0, 0], "triangles": [0, 1, 2]})");
    const auto c =
        mesh_from(R"({"positions": [0, 0, 0, 1, 0, 0, 0, 1, 0.5], "triangles": [0, 1, 2]})");
    EXPECT_EQ(protocol::mesh_store::id_of(a), protocol::mesh_store::id_of(b));
    EXPECT_NE(protocol::mesh_store::id_of(a), protocol::mesh_store::id_of(c));
    EXPECT_TRUE(protocol::mesh_store::well_formed(protocol::mesh_store::id_of(a)));
    EXPECT_EQ(protocol::mesh_store::id_of(a).rfind("sha256:", 0), 0u);
}

TEST(MeshStore, WellFormedIdsOnly) {
    const std::string hex(64, 'a');
    EXPECT_TRUE(protocol::mesh_store::well_formed("sha256:" + hex));
    EXPECT_FALSE(protocol::mesh_store::well_formed("sha256:" + std::string(64, 'A')));
    EXPECT_FALSE(protocol::mesh_store::well_formed("sha256:" + hex.substr(1)));
    EXPECT_FALSE(protocol::mesh_store::well_formed("sha512:" + hex));
    EXPECT_FALSE(protocol::mesh_store::well_formed(hex));
    EXPECT_FALSE(protocol::mesh_store::well_formed("sha256:" + std::string(63, 'a') + "g"));
}

TEST(MeshStore, TheSameMeshTwiceIsOneEntry) {
    protocol::mesh_store store(1 << 20);
    const auto first = store.put(triangle(0));
    const auto second = store.put(triangle(0));
    EXPECT_TRUE(first.created);
    EXPECT_TRUE(first.kept);
    EXPECT_FALSE(second.created);
    EXPECT_TRUE(second.kept);
    EXPECT_EQ(first.id, second.id);
    EXPECT_EQ(store.snapshot().entries, 1u);
    EXPECT_EQ(store.snapshot().bytes, protocol::mesh_store::charge(*first.mesh));
}

TEST(MeshStore, FindCountsHitsAndMisses) {
    protocol::mesh_store store(1 << 20);
    const auto put = store.put(triangle(0));
    const auto found = store.find(put.id);
    ASSERT_NE(found, nullptr);
    EXPECT_EQ(found->positions, triangle(0).positions);
    EXPECT_EQ(found->digest, put.id.substr(7));
    EXPECT_EQ(store.find(protocol::mesh_store::id_of(triangle(1))), nullptr);
    EXPECT_EQ(store.snapshot().hits, 1u);
    EXPECT_EQ(store.snapshot().misses, 1u);
}

TEST(MeshStore, TheLeastRecentlyUsedGoFirst) {
    const auto charge =
        protocol::mesh_store::charge(*protocol::mesh_store(1 << 20).put(triangle(0)).mesh);
    protocol::mesh_store store(2 * charge); // room for two
    const auto a = store.put(triangle(0));
    const auto b = store.put(triangle(1));
    ASSERT_NE(store.find(a.id), nullptr); // a is now the more recently used
    const auto c = store.put(triangle(2));
    EXPECT_TRUE(c.kept);
    EXPECT_NE(store.find(a.id), nullptr);
    EXPECT_EQ(store.find(b.id), nullptr);
    EXPECT_NE(store.find(c.id), nullptr);
    const auto counts = store.snapshot();
    EXPECT_EQ(counts.entries, 2u);
    EXPECT_EQ(counts.evictions, 1u);
    EXPECT_EQ(counts.bytes, 2 * charge);
}

TEST(MeshStore, AMeshLargerThanTheBudgetIsNotKept) {
    protocol::mesh_store store(100); // less than entry_overhead_bytes alone
    const auto put = store.put(triangle(0));
    EXPECT_TRUE(put.created);
    EXPECT_FALSE(put.kept);
    ASSERT_NE(put.mesh, nullptr);
    EXPECT_EQ(store.find(put.id), nullptr);
    EXPECT_EQ(store.snapshot().entries, 0u);
    EXPECT_EQ(store.snapshot().bytes, 0u);
}

TEST(MeshStore, EraseRemovesOnce) {
    protocol::mesh_store store(1 << 20);
    const auto put = store.put(triangle(0));
    EXPECT_TRUE(store.erase(put.id));
    EXPECT_FALSE(store.erase(put.id));
    EXPECT_EQ(store.find(put.id), nullptr);
    EXPECT_EQ(store.snapshot().bytes, 0u);
    EXPECT_EQ(store.snapshot().entries, 0u);
}

TEST(MeshStore, FactsCountTrianglesAfterTheFanAndBoundThePositions) {
    const auto facts = protocol::facts_of(
        mesh_from(R"({"positions": [0, 0, 0, 2, 0, 0, 2, 1, 0, 0, 1, -3, 1, 2, 0],)"
                  R"( "faces": [[0, 1, 2, 3], [3, 2, 4]]})"));
    EXPECT_EQ(facts.vertices, 5u);
    EXPECT_EQ(facts.faces, 2u);
    EXPECT_EQ(facts.triangles, 3u);
    EXPECT_EQ(facts.low, glm::dvec3(0, 0, -3));
    EXPECT_EQ(facts.high, glm::dvec3(2, 2, 0));
}

} // namespace
