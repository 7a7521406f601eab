// Explicit meshes: what a user sends as faces must come out as the triangles and normals of
// docs/protocol.md sections 2 and 4.

#include "geometry_support.hpp"

#include <halfway/protocol/mesh_size.hpp>
#include <halfway/renderer/geometry/mesh_builder.hpp>
#include <halfway/renderer/geometry/newell.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace halfway::renderer {
namespace {

using testing::angle_between;
using testing::triangle_cross;

protocol::explicit_mesh make_mesh(const std::vector<glm::dvec3>& positions,
                                  const std::vector<std::vector<std::uint32_t>>& faces,
                                  protocol::normals_mode mode = protocol::normals_mode::smooth) {
    protocol::explicit_mesh m;
    for (const glm::dvec3& p : positions) {
        m.positions.insert(m.positions.end(), {p.x, p.y, p.z});
    }
    for (const auto& face : faces) {
        m.face_sizes.push_back(static_cast<std::uint32_t>(face.size()));
        m.indices.insert(m.indices.end(), face.begin(), face.end());
    }
    m.mode = mode;
    return m;
}

void expect_within_drawn_size(const protocol::explicit_mesh& m, const mesh_data& out) {
    const std::optional<protocol::mesh_size> size = protocol::drawn_size(m);
    ASSERT_TRUE(size.has_value());
    EXPECT_LE(out.vertex_count(), size->vertices);
    EXPECT_LE(out.triangle_count(), size->triangles);
}

// Two triangles sharing the edge v0-v1: one of area 2 facing +z, one of area 1 facing +y.
// The shared vertices get the area-weighted mean (0, 2, 4) / |(0, 2, 4)|.
TEST(BuildMesh, SmoothNormalsAreAreaWeighted) {
    const protocol::explicit_mesh m =
        make_mesh({{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {0, 0, 1}}, {{0, 1, 2}, {1, 0, 3}});
    const mesh_data out = build_mesh(m);
    ASSERT_EQ(out.vertex_count(), 4u);
    const glm::dvec3 shared = glm::normalize(glm::dvec3(0, 2, 4));
    EXPECT_LT(glm::length(out.normals[0] - shared), 1e-15);
    EXPECT_LT(glm::length(out.normals[1] - shared), 1e-15);
    EXPECT_EQ(out.normals[2], glm::dvec3(0, 0, 1));
    EXPECT_EQ(out.normals[3], glm::dvec3(0, 1, 0));
    EXPECT_EQ(out.indices, (std::vector<std::uint32_t>{0, 1, 2, 1, 0, 3}));
    expect_within_drawn_size(m, out);
}

// Zero-area faces draw nothing and must not pull on the normals; a vertex that only they use
// must not be drawn either (it would be a stray point in the vertex buffer with no normal).
TEST(BuildMesh, ZeroAreaFacesAndTheirOwnVerticesAreDropped) {
    const protocol::explicit_mesh m = make_mesh(
        {
            {0, 0, 0},       // 0: kept face
            {1, 0, 0},       // 1: kept face
            {0, 1, 0},       // 2: kept face, also in the collinear one
            {0, 2, 0},       // 3: only in the collinear face
            {0, 3, 0},       // 4: only in the collinear face
            {5, 5, 5},       // 5: only in the repeated-index face
            {0.5, 1e-17, 0}, // 6: a "sliver" of area 5e-18: rounding noise, dropped
            {9, 9, 9},       // 7: used by no face at all
        },
        {{0, 1, 2}, {2, 3, 4}, {5, 5, 5}, {0, 1, 6}, {2, 3, 3, 4}});
    const mesh_data out = build_mesh(m);
    ASSERT_EQ(out.vertex_count(), 3u);
    EXPECT_EQ(out.positions, (std::vector<glm::dvec3>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}));
    EXPECT_EQ(out.indices, (std::vector<std::uint32_t>{0, 1, 2}));
    for (const glm::dvec3& n : out.normals) {
        EXPECT_EQ(n, glm::dvec3(0, 0, 1));
    }
    expect_within_drawn_size(m, out);
}

// A genuine sliver, area 1e-10 of its squared extent, is geometry the user drew: kept, with
// its normal. Its threshold is 64 * 3 * DBL_EPSILON = 4e-14 of the squared extent.
TEST(BuildMesh, ThinSliverIsKept) {
    // At the origin, 1 wide; at 1e7, 1024 wide so that its 2e-7 height is still 100 ulps of
    // the coordinates (an input that rounds to collinear has no area left to keep).
    for (const auto& [offset, width] : {std::pair{0.0, 1.0}, std::pair{1e7, 1024.0}}) {
        const glm::dvec3 o(offset, -offset, offset);
        const protocol::explicit_mesh m =
            make_mesh({o, o + width * glm::dvec3(1, 0, 0), o + width * glm::dvec3(0.5, 0, 2e-10)},
                      {{0, 2, 1}});
        const mesh_data out = build_mesh(m);
        ASSERT_EQ(out.triangle_count(), 1u) << offset;
        for (const glm::dvec3& n : out.normals) {
            // At the origin: to the input's precision, 1e-16 / 2e-10 ~ 1e-6; at 1e7 the apex
            // rounds by up to 1e-9 against a height of 2e-7.
            EXPECT_LT(angle_between(n, {0, 1, 0}), offset == 0 ? 1e-5 : 2e-2) << offset;
        }
    }
}

TEST(BuildMesh, FlatModeGivesEachFaceItsOwnVertices) {
    // Two faces of a unit cube's corner sharing an edge, one of them a quad.
    const protocol::explicit_mesh m =
        make_mesh({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}},
                  {{0, 3, 2, 1}, {0, 1, 5, 4}}, protocol::normals_mode::flat);
    const mesh_data out = build_mesh(m);
    ASSERT_EQ(out.vertex_count(), 8u);
    ASSERT_EQ(out.triangle_count(), 4u);
    for (int k = 0; k < 4; ++k) {
        EXPECT_EQ(out.normals[k], glm::dvec3(0, 0, -1));
        EXPECT_EQ(out.normals[4 + k], glm::dvec3(0, -1, 0));
    }
    // Each face a fan over its own copies, in face order.
    EXPECT_EQ(out.indices, (std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7}));
    EXPECT_EQ(out.positions[4], glm::dvec3(0, 0, 0));
    EXPECT_EQ(out.positions[6], glm::dvec3(1, 0, 1));
    expect_within_drawn_size(m, out);
}

TEST(BuildMesh, GivenNormalsAreKeptNormalized) {
    protocol::explicit_mesh m =
        make_mesh({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {7, 7, 7}}, {{0, 1, 2}});
    m.normals = std::vector<double>{0, 0, 3, 1, 1, 1, -2, 0, 0, 0, 5, 0};
    const mesh_data out = build_mesh(m);
    ASSERT_EQ(out.vertex_count(), 3u);
    EXPECT_EQ(out.normals[0], glm::dvec3(0, 0, 1));
    EXPECT_LT(glm::length(out.normals[1] - glm::dvec3(1, 1, 1) / std::sqrt(3.0)), 1e-16);
    // Taken as is, even against the face: the user's normals are the user's.
    EXPECT_EQ(out.normals[2], glm::dvec3(-1, 0, 0));
}

// A concave face is drawn as its own area, wound like it, normals from Newell.
TEST(BuildMesh, ConcaveFaceIsEarClipped) {
    const protocol::explicit_mesh m =
        make_mesh({{0, 0, 0}, {2, 0, 0}, {2, 0, -1}, {1, 0, -1}, {1, 0, -2}, {0, 0, -2}},
                  {{0, 1, 2, 3, 4, 5}});
    const mesh_data out = build_mesh(m);
    ASSERT_EQ(out.triangle_count(), 4u);
    double area = 0;
    for (std::size_t t = 0; t < out.triangle_count(); ++t) {
        const glm::dvec3 c = triangle_cross(out, t);
        EXPECT_GT(c.y, 0);
        area += glm::length(c) / 2;
    }
    EXPECT_NEAR(area, 3, 1e-15);
    for (const glm::dvec3& n : out.normals) {
        EXPECT_EQ(n, glm::dvec3(0, 1, 0));
    }
}

// A mesh gets the same normals at any scale and far from the origin, as at unit size.
TEST(BuildMesh, NormalsDoNotDependOnOffsetOrScale) {
    // An octahedron: each vertex normal is the mean of four face normals, i.e. the vertex
    // direction itself.
    const std::vector<glm::dvec3> v{{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                    {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
    const std::vector<std::vector<std::uint32_t>> faces{{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                                        {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
    struct placement {
        double scale, offset, tolerance;
    };
    // At 1e7 a unit mesh's coordinates round to 1.9e-9, which turns its normals by about that.
    for (const placement& at :
         {placement{1, 0, 1e-15}, placement{1e-200, 0, 1e-15}, placement{1e200, 0, 1e-15},
          placement{3, 0, 1e-15}, placement{1, 1e7, 1e-8}, placement{1e-200, 1e-190, 1e-15}}) {
        std::vector<glm::dvec3> moved;
        moved.reserve(v.size());
        for (const glm::dvec3& p : v) {
            moved.push_back(p * at.scale + glm::dvec3(at.offset, 2 * at.offset, -at.offset));
        }
        const mesh_data out = build_mesh(make_mesh(moved, faces));
        ASSERT_EQ(out.vertex_count(), 6u) << at.scale << " " << at.offset;
        for (std::size_t k = 0; k < 6; ++k) {
            EXPECT_LT(angle_between(out.normals[k], v[k]), at.tolerance)
                << at.scale << " " << at.offset;
            EXPECT_EQ(out.positions[k], moved[k]);
        }
    }
}

TEST(BuildMesh, TrianglesListAndDispatch) {
    protocol::explicit_mesh m = make_mesh({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}});
    EXPECT_EQ(build_mesh(protocol::mesh{m}).triangle_count(), 1u);
    EXPECT_EQ(build_mesh(protocol::mesh{protocol::box{}}).triangle_count(), 12u);
}

} // namespace
} // namespace halfway::renderer
