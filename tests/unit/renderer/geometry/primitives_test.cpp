// The analytic primitives: what the renderer draws must match what the protocol promises
// (counts that the limits were checked against, exact normals, outward faces, closed
// surfaces with the right size).

#include "geometry_support.hpp"

#include <halfway/protocol/mesh_size.hpp>
#include <halfway/renderer/geometry/mesh_builder.hpp>
#include <halfway/renderer/geometry/primitives.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

namespace halfway::renderer {
namespace {

using testing::angle_between;
using testing::closed_and_oriented;
using testing::signed_volume;
using testing::surface_area;
using testing::triangle_cross;

constexpr double pi = std::numbers::pi;

// The analytic normal of vertex v, computed independently from the builders (std::sin and
// std::cos of radian angles, from the documented vertex layout).
using normal_oracle = std::function<glm::dvec3(std::size_t v)>;

glm::dvec3 around_y(double phi) {
    return {std::cos(phi), 0, -std::sin(phi)};
}

struct primitive_case {
    std::string name;
    protocol::mesh shape;
    std::uint64_t expected_vertices; // the count formulas of primitives.hpp, written out again
    std::uint64_t expected_triangles;
    bool closed;
    normal_oracle normal;
};

std::vector<primitive_case> cases() {
    std::vector<primitive_case> out;
    for (const protocol::sphere s : {protocol::sphere{}, protocol::sphere{1, 3, 2},
                                     protocol::sphere{2.5, 7, 5}, protocol::sphere{0.1, 64, 33}}) {
        const std::uint32_t slices = *s.slices.fixed();
        const std::uint32_t stacks = *s.stacks.fixed();
        const std::uint64_t row = slices + 1;
        out.push_back({"sphere " + std::to_string(slices) + "x" + std::to_string(stacks), s,
                       (stacks + 1ull) * row, 2ull * slices * (stacks - 1), true,
                       [slices, stacks, row](std::size_t v) {
                           const std::size_t i = v / row; // the vertex's stack
                           const double theta = pi * static_cast<double>(i) / stacks;
                           const double phi = 2 * pi * static_cast<double>(v % row) / slices;
                           return glm::dvec3(std::sin(theta) * std::cos(phi), std::cos(theta),
                                             -std::sin(theta) * std::sin(phi));
                       }});
    }
    for (const protocol::box b : {protocol::box{}, protocol::box{{2, 0.5, 3}}}) {
        out.push_back({"box", b, 24, 12, true, [](std::size_t v) {
                           static const glm::dvec3 normals[] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                                                {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
                           return normals[v / 4];
                       }});
    }
    for (const protocol::plane p : {protocol::plane{}, protocol::plane{{3, 1}, 4, 7}}) {
        out.push_back({"plane", p, (p.divisions_x + 1ull) * (p.divisions_z + 1),
                       2ull * p.divisions_x * p.divisions_z, false, [](std::size_t) {
                           return glm::dvec3(0, 1, 0);
                       }});
    }
    for (const protocol::cylinder c : {protocol::cylinder{}, protocol::cylinder{1, 2, 3, 1, false},
                                       protocol::cylinder{0.3, 4, 17, 5, true}}) {
        const std::uint64_t row = c.slices + 1;
        const std::uint64_t side = (c.stacks + 1) * row;
        out.push_back({"cylinder " + std::to_string(c.slices) + "x" + std::to_string(c.stacks), c,
                       side + (c.caps ? 2 * (c.slices + 2ull) : 0),
                       2ull * c.slices * c.stacks + (c.caps ? 2ull * c.slices : 0), c.caps,
                       [c, row, side](std::size_t v) {
                           if (v < side) {
                               return around_y(2 * pi * static_cast<double>(v % row) / c.slices);
                           }
                           // bottom cap first, then top cap, slices + 2 vertices each
                           return glm::dvec3(0, v - side < c.slices + 2ull ? -1 : 1, 0);
                       }});
    }
    for (const protocol::cone c : {protocol::cone{}, protocol::cone{1, 2, 3, 1, false},
                                   protocol::cone{2, 0.5, 9, 4, true}}) {
        const std::uint64_t row = c.slices + 1;
        const std::uint64_t side = (c.stacks + 1) * row;
        out.push_back({"cone " + std::to_string(c.slices) + "x" + std::to_string(c.stacks), c,
                       side + (c.cap ? c.slices + 2ull : 0),
                       c.slices * (2ull * c.stacks - 1) + (c.cap ? c.slices : 0), c.cap,
                       [c, row, side](std::size_t v) {
                           if (v >= side) {
                               return glm::dvec3(0, -1, 0);
                           }
                           const double phi = 2 * pi * static_cast<double>(v % row) / c.slices;
                           // Perpendicular to the generator (-r cos, h, r sin) and to the
                           // circle's tangent, pointing away from the axis.
                           return glm::normalize(c.height * around_y(phi) +
                                                 glm::dvec3(0, c.radius, 0));
                       }});
    }
    for (const protocol::torus t :
         {protocol::torus{}, protocol::torus{2, 0.5, 3, 3}, protocol::torus{1, 0.9, 17, 11}}) {
        const std::uint32_t slices = *t.slices.fixed();
        const std::uint32_t stacks = *t.stacks.fixed();
        const std::uint64_t row = stacks + 1;
        out.push_back({"torus " + std::to_string(slices) + "x" + std::to_string(stacks), t,
                       (slices + 1ull) * row, 2ull * slices * stacks, true,
                       [slices, stacks, row](std::size_t v) {
                           const std::size_t i = v / row; // the vertex's slice
                           const double phi = 2 * pi * static_cast<double>(i) / slices;
                           const double psi = 2 * pi * static_cast<double>(v % row) / stacks;
                           return std::cos(psi) * around_y(phi) + glm::dvec3(0, std::sin(psi), 0);
                       }});
    }
    return out;
}

// The limits are checked against drawn_size() before anything is built, so a mismatch would
// let a scene past max_vertices / max_triangles or reject one that fits.
TEST(Primitives, CountsEqualDrawnSize) {
    for (const primitive_case& c : cases()) {
        SCOPED_TRACE(c.name);
        const mesh_data mesh = build_mesh(c.shape);
        const std::optional<protocol::mesh_size> size = protocol::drawn_size(c.shape);
        ASSERT_TRUE(size.has_value());
        EXPECT_EQ(mesh.vertex_count(), size->vertices);
        EXPECT_EQ(mesh.triangle_count(), size->triangles);
        EXPECT_EQ(mesh.vertex_count(), c.expected_vertices);
        EXPECT_EQ(mesh.triangle_count(), c.expected_triangles);
        EXPECT_EQ(mesh.normals.size(), mesh.positions.size());
        EXPECT_EQ(mesh.indices.size() % 3, 0u);
        for (const std::uint32_t i : mesh.indices) {
            ASSERT_LT(i, mesh.vertex_count());
        }
    }
}

// 1e-12 leaves room for the ulp-level differences between the builders' octant-reduced sines
// and std::sin of a rounded radian angle (a few 1e-16), and nothing for a wrong formula.
TEST(Primitives, NormalsAreUnitAndAnalytic) {
    for (const primitive_case& c : cases()) {
        SCOPED_TRACE(c.name);
        const mesh_data mesh = build_mesh(c.shape);
        for (std::size_t v = 0; v < mesh.vertex_count(); ++v) {
            EXPECT_NEAR(glm::length(mesh.normals[v]), 1.0, 1e-12) << "vertex " << v;
            const glm::dvec3 expected = c.normal(v);
            EXPECT_NEAR(glm::length(mesh.normals[v] - expected), 0.0, 1e-12) << "vertex " << v;
        }
    }
}

// Back-face culling and two-sided lighting both read the winding: every triangle must face
// the way its vertex normals do, and none may be degenerate.
TEST(Primitives, TrianglesFaceOutward) {
    for (const primitive_case& c : cases()) {
        SCOPED_TRACE(c.name);
        const mesh_data mesh = build_mesh(c.shape);
        for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
            const glm::dvec3 cross = triangle_cross(mesh, t);
            ASSERT_GT(glm::length(cross), 0.0) << "triangle " << t;
            for (int k = 0; k < 3; ++k) {
                EXPECT_GT(glm::dot(cross, mesh.normals[mesh.indices[3 * t + k]]), 0.0)
                    << "triangle " << t << " corner " << k;
            }
        }
    }
}

// A crack along a seam or at a pole shows as a line of background pixels.
TEST(Primitives, ClosedPrimitivesAreWatertight) {
    for (const primitive_case& c : cases()) {
        if (c.closed) {
            SCOPED_TRACE(c.name);
            EXPECT_TRUE(closed_and_oriented(build_mesh(c.shape)));
        }
    }
}

TEST(Sphere, VerticesFollowTheProtocolFormula) {
    for (const protocol::sphere s :
         {protocol::sphere{}, protocol::sphere{3, 5, 3}, protocol::sphere{0.5, 12, 6}}) {
        const mesh_data mesh = build_sphere(s);
        const std::uint32_t slices = *s.slices.fixed();
        const std::uint32_t stacks = *s.stacks.fixed();
        const std::size_t row = slices + 1;
        for (std::size_t i = 0; i <= stacks; ++i) {
            for (std::size_t j = 0; j <= slices; ++j) {
                const glm::dvec3 p = mesh.positions[i * row + j];
                const double theta = pi * static_cast<double>(i) / stacks;
                const double phi = 2 * pi * static_cast<double>(j) / slices;
                const glm::dvec3 formula =
                    s.radius * glm::dvec3(std::sin(theta) * std::cos(phi), std::cos(theta),
                                          -std::sin(theta) * std::sin(phi));
                // std::sin of the rounded 2 pi j / n is itself off by up to ~1e-15.
                EXPECT_NEAR(glm::length(p - formula), 0.0, 4e-15 * s.radius);
                // The seam repeats j = 0 exactly, so no crack can open there.
                EXPECT_EQ(mesh.positions[i * row + slices], mesh.positions[i * row]);
            }
        }
        // Poles and (for an even stack count) the equator are exact, not 1e-16 off.
        for (std::size_t j = 0; j <= slices; ++j) {
            EXPECT_EQ(mesh.positions[j], glm::dvec3(0, s.radius, 0));
            EXPECT_EQ(mesh.positions[stacks * row + j], glm::dvec3(0, -s.radius, 0));
            if (stacks % 2 == 0) {
                EXPECT_EQ(mesh.positions[stacks / 2 * row + j].y, 0.0);
            }
        }
        if (stacks % 2 == 0) {
            EXPECT_EQ(mesh.positions[stacks / 2 * row], glm::dvec3(s.radius, 0, 0));
        }
    }
}

TEST(Sphere, TrianglesAreTheProtocolSplit) {
    const protocol::sphere s{1, 4, 3};
    const mesh_data mesh = build_sphere(s);
    const std::uint32_t slices = *s.slices.fixed();
    const std::uint32_t stacks = *s.stacks.fixed();
    const std::uint32_t row = slices + 1;
    std::vector<std::uint32_t> expected;
    for (std::uint32_t i = 0; i < stacks; ++i) {
        for (std::uint32_t j = 0; j < slices; ++j) {
            const std::uint32_t a = i * row + j, b = a + row, c = b + 1, d = a + 1;
            if (i + 1 < stacks) {
                expected.insert(expected.end(), {a, b, c});
            }
            if (i > 0) {
                expected.insert(expected.end(), {a, c, d});
            }
        }
    }
    EXPECT_EQ(mesh.indices, expected);
}

double relative_error(double value, double exact) {
    return std::abs(value - exact) / exact;
}

// An inscribed polyhedron converges to the smooth surface with the square of the angular
// step: doubling the tessellation must cut the error about fourfold (asserted as > 3x), and
// at 256 slices, a step of 0.025 rad, the error is a fraction of the step squared (6e-4).
TEST(Sphere, AreaAndVolumeConverge) {
    const double r = 1.5;
    const double area = 4 * pi * r * r;
    const double volume = 4.0 / 3.0 * pi * r * r * r;
    double last_area_error = 1;
    double last_volume_error = 1;
    for (std::uint32_t slices : {16u, 32u, 64u, 128u, 256u}) {
        const mesh_data mesh = build_sphere({r, slices, slices / 2});
        const double v = signed_volume(mesh);
        EXPECT_GT(v, 0);
        const double area_error = relative_error(surface_area(mesh), area);
        const double volume_error = relative_error(v, volume);
        EXPECT_LT(area_error, last_area_error / 3) << slices;
        EXPECT_LT(volume_error, last_volume_error / 3) << slices;
        last_area_error = area_error;
        last_volume_error = volume_error;
    }
    EXPECT_LT(last_area_error, 2e-4);
    EXPECT_LT(last_volume_error, 4e-4);
}

TEST(Torus, AreaAndVolumeConverge) {
    const double major = 2;
    const double minor = 0.5;
    const double area = 4 * pi * pi * major * minor;
    const double volume = 2 * pi * pi * major * minor * minor;
    double last_area_error = 1;
    double last_volume_error = 1;
    for (std::uint32_t n : {12u, 24u, 48u, 96u, 192u}) {
        const mesh_data mesh = build_torus({major, minor, 2 * n, n});
        const double v = signed_volume(mesh);
        EXPECT_GT(v, 0);
        const double area_error = relative_error(surface_area(mesh), area);
        const double volume_error = relative_error(v, volume);
        EXPECT_LT(area_error, last_area_error / 3) << n;
        EXPECT_LT(volume_error, last_volume_error / 3) << n;
        last_area_error = area_error;
        last_volume_error = volume_error;
    }
    EXPECT_LT(last_area_error, 4e-4);
    EXPECT_LT(last_volume_error, 4e-4);
}

// Box, cylinder and cone are polyhedra with known exact measures: a regular n-gon prism and
// pyramid. 1e-12 relative covers the rounding of summing a few hundred triangles.
TEST(Box, AreaAndVolumeAreExact) {
    const glm::dvec3 size{2, 0.5, 3};
    const mesh_data mesh = build_box({size});
    EXPECT_NEAR(signed_volume(mesh), size.x * size.y * size.z, 1e-12);
    EXPECT_NEAR(surface_area(mesh), 2 * (size.x * size.y + size.y * size.z + size.z * size.x),
                1e-12);
}

TEST(Plane, AreaIsExactAndBoundaryLiesOnTheEdges) {
    const protocol::plane p{{3, 1}, 4, 7};
    const mesh_data mesh = build_plane(p);
    EXPECT_NEAR(surface_area(mesh), 3.0, 1e-12);
    EXPECT_EQ(mesh.positions.front(), glm::dvec3(-1.5, 0, -0.5));
    EXPECT_EQ(mesh.positions.back(), glm::dvec3(1.5, 0, 0.5));
}

TEST(Cylinder, AreaAndVolumeMatchThePrism) {
    for (const protocol::cylinder c :
         {protocol::cylinder{0.3, 4, 17, 5, true}, protocol::cylinder{}}) {
        const double n = c.slices;
        const double polygon_area = n / 2 * c.radius * c.radius * std::sin(2 * pi / n);
        const double perimeter = n * 2 * c.radius * std::sin(pi / n);
        const mesh_data mesh = build_cylinder(c);
        EXPECT_NEAR(relative_error(signed_volume(mesh), polygon_area * c.height), 0, 1e-12);
        EXPECT_NEAR(relative_error(surface_area(mesh), perimeter * c.height + 2 * polygon_area), 0,
                    1e-12);
        // Without caps the side alone: open, but its area is still exact.
        protocol::cylinder open = c;
        open.caps = false;
        EXPECT_NEAR(relative_error(surface_area(build_cylinder(open)), perimeter * c.height), 0,
                    1e-12);
    }
}

TEST(Cone, AreaAndVolumeMatchThePyramid) {
    for (const protocol::cone c : {protocol::cone{2, 0.5, 9, 4, true}, protocol::cone{}}) {
        const double n = c.slices;
        const double polygon_area = n / 2 * c.radius * c.radius * std::sin(2 * pi / n);
        // Each side facet is a triangle over a chord of the base, with the slant height to the
        // chord's midpoint; stacks only subdivide those planar facets.
        const double chord = 2 * c.radius * std::sin(pi / n);
        const double apothem = c.radius * std::cos(pi / n);
        const double side = n * chord / 2 * std::hypot(c.height, apothem);
        const mesh_data mesh = build_cone(c);
        EXPECT_NEAR(relative_error(signed_volume(mesh), polygon_area * c.height / 3), 0, 1e-12);
        EXPECT_NEAR(relative_error(surface_area(mesh), side + polygon_area), 0, 1e-12);
    }
}

TEST(Cone, ApexVerticesCarryTheirGeneratorsNormal) {
    const protocol::cone c{1, 2, 8, 3, false};
    const mesh_data mesh = build_cone(c);
    const std::uint32_t row = c.slices + 1;
    for (std::uint32_t j = 0; j <= c.slices; ++j) {
        const std::uint32_t apex = c.stacks * row + j;
        EXPECT_EQ(mesh.positions[apex], glm::dvec3(0, c.height / 2, 0));
        // Perpendicular to the straight line from the base vertex to the apex.
        const glm::dvec3 generator = mesh.positions[apex] - mesh.positions[j];
        EXPECT_NEAR(glm::dot(mesh.normals[apex], generator), 0, 1e-15);
        EXPECT_NEAR(angle_between(mesh.normals[apex], mesh.normals[j]), 0, 1e-15);
    }
}

} // namespace
} // namespace halfway::renderer
