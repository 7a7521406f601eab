// Newell's teapot: the patch data as typed in (renderer/geometry/teapot_patches.hpp) checked by
// what the real teapot is (patches that join without gaps, its symmetries, its known bounding box),
// the normals at its degenerate corners, and the primitive's mesh (counts, no cracks, outward
// faces, unit normals everywhere).

#include "geometry_support.hpp"

#include <halfway/protocol/mesh_size.hpp>
#include <halfway/renderer/geometry/mesh_builder.hpp>
#include <halfway/renderer/geometry/primitives.hpp>
#include <halfway/renderer/geometry/teapot.hpp>
#include <halfway/renderer/geometry/teapot_patches.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <set>
#include <vector>

namespace halfway::renderer {
namespace {

namespace data = renderer::teapot_data;
constexpr std::size_t patch_count = data::patch_count;

glm::dvec3 at(std::size_t patch, double u, double v) {
    return teapot::derivatives(patch, u, v).position;
}

// A patch edge as a curve of t in [0, 1]: edge 0 is v = 0, 1 is v = 1, 2 is u = 0, 3 is u = 1.
glm::dvec3 edge_point(std::size_t patch, int edge, double t) {
    switch (edge) {
    case 0:
        return at(patch, t, 0);
    case 1:
        return at(patch, t, 1);
    case 2:
        return at(patch, 0, t);
    default:
        return at(patch, 1, t);
    }
}

constexpr int edge_samples = 16;

bool edge_is_point(std::size_t patch, int edge) {
    const glm::dvec3 first = edge_point(patch, edge, 0);
    for (int k = 1; k <= edge_samples; ++k) {
        if (glm::length(edge_point(patch, edge, double(k) / edge_samples) - first) > 1e-12) {
            return false;
        }
    }
    return true;
}

// Whether two edges are the same curve (in the same or the opposite direction) to 1e-12 at
// every sample, evaluated from each patch's own control points.
int coincide(std::size_t p, int e, std::size_t q, int f) {
    bool forward = true;
    bool backward = true;
    for (int k = 0; k <= edge_samples; ++k) {
        const double t = double(k) / edge_samples;
        const glm::dvec3 a = edge_point(p, e, t);
        forward = forward && glm::length(a - edge_point(q, f, t)) <= 1e-12;
        backward = backward && glm::length(a - edge_point(q, f, 1 - t)) <= 1e-12;
    }
    return forward ? 1 : backward ? -1 : 0;
}

struct edge_match {
    std::size_t patch;
    int edge;
    std::size_t other_patch;
    int other_edge;
    int direction;
};

std::vector<edge_match> shared_edges() {
    std::vector<edge_match> out;
    for (std::size_t p = 0; p < patch_count; ++p) {
        for (int e = 0; e < 4; ++e) {
            if (edge_is_point(p, e)) {
                continue;
            }
            for (std::size_t q = 0; q < patch_count; ++q) {
                for (int f = 0; f < 4; ++f) {
                    if (q == p && f == e) {
                        continue;
                    }
                    if (const int d = coincide(p, e, q, f); d != 0) {
                        out.push_back({p, e, q, f, d});
                    }
                }
            }
        }
    }
    return out;
}

TEST(TeapotData, IsThePublishedSetOf32PatchesOver306Points) {
    std::set<int> used;
    for (const auto& patch : data::patches) {
        for (const auto index : patch) {
            ASSERT_GE(index, 1);
            ASSERT_LE(index, 306);
            used.insert(index);
        }
    }
    // The published set carries four points no patch uses: the knob's top nudged by 0.002 in
    // +-x and +-y (205, 206, 216, 223).
    std::vector<int> unused;
    for (int i = 1; i <= 306; ++i) {
        if (used.count(i) == 0) {
            unused.push_back(i);
        }
    }
    EXPECT_EQ(unused, (std::vector<int>{205, 206, 216, 223}));
}

// C0 continuity: every edge of every patch is, to 1e-12, an edge of another patch, evaluated
// from both sides; except the 8 that collapse to a point (the knob's top, the base's centre) and
// the 16 that are the teapot's open boundaries: the rim's inner lip and the lid's rim (4 each),
// and the ends of the handle and the spout, where they meet the body (4 each).
TEST(TeapotData, PatchesJoinWithoutGapsAlongEverySharedEdge) {
    const auto matches = shared_edges();
    std::size_t points = 0;
    std::size_t free_edges = 0;
    for (std::size_t p = 0; p < patch_count; ++p) {
        for (int e = 0; e < 4; ++e) {
            if (edge_is_point(p, e)) {
                ++points;
                continue;
            }
            const auto shared = std::count_if(matches.begin(), matches.end(), [&](const auto& m) {
                return m.patch == p && m.edge == e;
            });
            EXPECT_LE(shared, 1) << "patch " << p << " edge " << e;
            if (shared == 0) {
                ++free_edges;
                // The open boundaries lie where the real teapot has them.
                const glm::dvec3 mid = edge_point(p, e, 0.5);
                const bool rim =
                    std::abs(mid.z - 2.4) < 1e-12 &&
                    (std::abs(std::hypot(edge_point(p, e, 0).x, edge_point(p, e, 0).y) - 1.4) <
                         1e-12 ||
                     std::abs(std::hypot(edge_point(p, e, 0).x, edge_point(p, e, 0).y) - 1.3) <
                         1e-12);
                const bool handle = p >= 12 && p < 16;
                const bool spout = p >= 16 && p < 20;
                EXPECT_TRUE(rim || handle || spout) << "patch " << p << " edge " << e;
            }
        }
    }
    EXPECT_EQ(points, 8u);
    EXPECT_EQ(free_edges, 16u);
    // Shared edges come in pairs.
    EXPECT_EQ(matches.size(), 32u * 4 - 8 - 16);
}

// Every patch's mirror image in y = 0 is a patch too (the teapot is symmetric about the plane
// through spout and handle), and the rim, body, lid and bottom are each four quarter turns of
// one patch about the z axis: checked on a 9 x 9 grid of points of every patch, which the
// symmetries map onto the grid points of the image patch.
TEST(TeapotData, IsSymmetricAsTheRealTeapot) {
    constexpr int n = 8;
    std::vector<glm::dvec3> all;
    std::vector<glm::dvec3> rotational;
    for (std::size_t p = 0; p < patch_count; ++p) {
        for (int i = 0; i <= n; ++i) {
            for (int j = 0; j <= n; ++j) {
                const glm::dvec3 point = at(p, double(j) / n, double(i) / n);
                all.push_back(point);
                if (p < 12 || p >= 20) {
                    rotational.push_back(point);
                }
            }
        }
    }
    const auto found = [](const std::vector<glm::dvec3>& among, glm::dvec3 point) {
        return std::any_of(among.begin(), among.end(),
                           [&](const glm::dvec3& q) { return glm::length(q - point) <= 1e-12; });
    };
    for (const glm::dvec3& p : all) {
        ASSERT_TRUE(found(all, {p.x, -p.y, p.z})) << p.x << " " << p.y << " " << p.z;
    }
    for (const glm::dvec3& p : rotational) {
        ASSERT_TRUE(found(rotational, {-p.y, p.x, p.z})) << p.x << " " << p.y << " " << p.z;
    }
}

// The known bounding box: x from the handle's -3 to the spout's tip at 3.434, y +-2 (the body's
// widest circle), z from the base at 0 to the knob's top at 3.15.
TEST(TeapotData, BoundingBoxIsTheKnownOne) {
    constexpr int n = 400;
    glm::dvec3 low(std::numeric_limits<double>::infinity());
    glm::dvec3 high(-std::numeric_limits<double>::infinity());
    for (std::size_t p = 0; p < patch_count; ++p) {
        for (int i = 0; i <= n; ++i) {
            for (int j = 0; j <= n; ++j) {
                const glm::dvec3 point = at(p, double(j) / n, double(i) / n);
                low = glm::min(low, point);
                high = glm::max(high, point);
            }
        }
    }
    EXPECT_NEAR(low.x, -3.0, 1e-12);
    EXPECT_NEAR(high.x, 3.434, 5e-4);
    EXPECT_NEAR(low.y, -2.0, 1e-12);
    EXPECT_NEAR(high.y, 2.0, 1e-12);
    EXPECT_NEAR(low.z, 0.0, 1e-12);
    EXPECT_NEAR(high.z, 3.15, 1e-12);
    // The centre the primitive is placed on (teapot.hpp), to the stated precision.
    EXPECT_NEAR((low.x + high.x) / 2, teapot::newell_box_centre.x, 5e-4);
    EXPECT_NEAR((low.z + high.z) / 2, teapot::newell_box_centre.z, 1e-12);
}

// The degenerate corners: the first row of the knob's patches (20-23) is the knob's top and
// that of the bottom's (28-31) the base's centre, where dS/du vanishes. The normal there is the
// limit from inside the patch: finite, unit, straight up at the knob and straight down at the
// base, and the normals just inside the patch tend to it.
TEST(TeapotNormals, DegenerateCornersHaveTheLimitNormal) {
    for (std::size_t p = 20; p < 32; ++p) {
        if (p >= 24 && p < 28) {
            continue;
        }
        const glm::dvec3 expected(0, 0, p < 24 ? 1 : -1);
        for (int k = 0; k <= 16; ++k) {
            const double u = double(k) / 16;
            const auto d = teapot::derivatives(p, u, 0);
            EXPECT_LE(glm::length(d.du), 1e-12) << "a collapsed edge";
            const glm::dvec3 n = teapot::normal(d, u, 0);
            ASSERT_TRUE(std::isfinite(n.x) && std::isfinite(n.y) && std::isfinite(n.z));
            EXPECT_NEAR(glm::length(n), 1, 1e-14);
            EXPECT_GT(glm::dot(n, expected), 1 - 1e-12) << "patch " << p << " u " << u;
            for (const double v : {1e-9, 1e-6, 1e-3}) {
                const glm::dvec3 inside = teapot::evaluate(p, u, v).normal;
                EXPECT_LT(testing::angle_between(inside, n), 1e3 * v + 1e-9)
                    << "patch " << p << " u " << u << " v " << v;
            }
        }
    }
}

// Every normal a patch has, on a fine grid and at its corners, is finite and unit; the body's
// point away from the axis, the lid's up, the bottom's down, the handle's and the spout's away
// from y = 0 on their -y halves; across every shared edge the two patches' normals agree in
// orientation.
TEST(TeapotNormals, AreUnitAndPointOutEverywhere) {
    constexpr int n = 32;
    for (std::size_t p = 0; p < patch_count; ++p) {
        for (int i = 0; i <= n; ++i) {
            for (int j = 0; j <= n; ++j) {
                const double u = double(j) / n;
                const double v = double(i) / n;
                const auto point = teapot::evaluate(p, u, v);
                const glm::dvec3 nrm = point.normal;
                ASSERT_TRUE(std::isfinite(nrm.x) && std::isfinite(nrm.y) && std::isfinite(nrm.z))
                    << p << " " << u << " " << v;
                ASSERT_NEAR(glm::length(nrm), 1, 1e-14) << p << " " << u << " " << v;
                const glm::dvec3 x = point.position;
                if (p >= 4 && p < 12) {
                    EXPECT_GT(glm::dot(nrm, glm::dvec3(x.x, x.y, 0)), 0) << p << " " << u;
                } else if (p >= 24 && p < 28 && i < n) { // vertical at the lid's rim
                    EXPECT_GT(nrm.z, 0) << p << " " << u << " " << v;
                } else if (p >= 28 && i < n) {
                    EXPECT_LT(nrm.z, 0) << p << " " << u << " " << v;
                }
            }
        }
    }
    for (const std::size_t p : {12u, 16u}) { // the -y halves of the handle and of the spout
        EXPECT_LT(teapot::evaluate(p, 0.5, 0.5).normal.y, -0.9) << p;
    }
    for (const auto& m : shared_edges()) {
        for (int k = 1; k < edge_samples; ++k) {
            const double t = double(k) / edge_samples;
            const auto uv = [](int edge, double s) {
                return edge == 0   ? glm::dvec2(s, 0)
                       : edge == 1 ? glm::dvec2(s, 1)
                       : edge == 2 ? glm::dvec2(0, s)
                                   : glm::dvec2(1, s);
            };
            const glm::dvec2 a = uv(m.edge, t);
            const glm::dvec2 b = uv(m.other_edge, m.direction > 0 ? t : 1 - t);
            EXPECT_GT(glm::dot(teapot::evaluate(m.patch, a.x, a.y).normal,
                               teapot::evaluate(m.other_patch, b.x, b.y).normal),
                      0)
                << m.patch << "/" << m.edge << " and " << m.other_patch << "/" << m.other_edge;
        }
    }
}

TEST(TeapotMesh, CountsAreTheDocumentedOnesAndTheProtocolsToo) {
    for (const std::uint32_t n : {1u, 2u, 3u, 8u, 17u}) {
        protocol::teapot shape;
        shape.subdivisions = n;
        const mesh_data mesh = build_teapot(shape);
        EXPECT_EQ(mesh.vertex_count(), 32u * (n + 1) * (n + 1)) << n;
        EXPECT_EQ(mesh.triangle_count(), 64u * n * n - 8u * n) << n;
        const auto size = protocol::drawn_size(shape);
        ASSERT_TRUE(size);
        EXPECT_EQ(size->vertices, mesh.vertex_count());
        EXPECT_EQ(size->triangles, mesh.triangle_count());
        EXPECT_EQ(protocol::tessellation(shape), 32u * n * n);
    }
}

// In object space: `size` high, centred, the lid up, the spout towards +x; unit normals; faces
// wound counter-clockwise seen from outside (along the vertex normals); no triangle of zero
// area; and no cracks: a vertex on a shared patch edge has a twin, bit for bit, in the other
// patch.
TEST(TeapotMesh, IsCentredOutwardUnitAndWithoutCracks) {
    constexpr std::uint32_t n = 6;
    protocol::teapot shape;
    shape.size = 2;
    shape.subdivisions = n;
    const mesh_data mesh = build_mesh(shape);
    glm::dvec3 low(std::numeric_limits<double>::infinity());
    glm::dvec3 high(-std::numeric_limits<double>::infinity());
    for (std::size_t v = 0; v < mesh.vertex_count(); ++v) {
        low = glm::min(low, mesh.positions[v]);
        high = glm::max(high, mesh.positions[v]);
        ASSERT_NEAR(glm::length(mesh.normals[v]), 1, 1e-14);
    }
    EXPECT_NEAR(low.y, -1, 1e-12);
    EXPECT_NEAR(high.y, 1, 1e-12);
    // The spout's tip (its maximum lies between this grid's vertices) against the handle.
    EXPECT_NEAR(high.x, -low.x, 0.005);
    EXPECT_GT(high.x, 2) << "the spout is +x";
    EXPECT_NEAR(low.z, -high.z, 1e-12);
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        const glm::dvec3 face = testing::triangle_cross(mesh, t);
        ASSERT_GT(glm::length(face), 0) << t;
        const glm::dvec3 mean = mesh.normals[mesh.indices[3 * t]] +
                                mesh.normals[mesh.indices[3 * t + 1]] +
                                mesh.normals[mesh.indices[3 * t + 2]];
        EXPECT_GT(glm::dot(face, mean), 0) << "triangle " << t;
    }
    const std::size_t row = n + 1;
    const auto vertex_on = [&](std::size_t patch, int edge, std::size_t k) {
        const std::size_t i = edge == 0 ? 0 : edge == 1 ? n : k;
        const std::size_t j = edge == 0 || edge == 1 ? k : edge == 2 ? 0 : n;
        return patch * row * row + i * row + j;
    };
    for (const auto& m : shared_edges()) {
        for (std::size_t k = 0; k <= n; ++k) {
            const glm::dvec3 mine = mesh.positions[vertex_on(m.patch, m.edge, k)];
            const glm::dvec3 theirs =
                mesh.positions[vertex_on(m.other_patch, m.other_edge, m.direction > 0 ? k : n - k)];
            ASSERT_EQ(mine, theirs) << m.patch << "/" << m.edge << " and " << m.other_patch << "/"
                                    << m.other_edge << " at " << k;
        }
    }
}

} // namespace
} // namespace halfway::renderer
