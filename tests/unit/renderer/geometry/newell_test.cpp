// Newell's normal (docs/protocol.md section 4): exact for planar polygons, the best-fit direction
// for non-planar ones, stable on slivers where a corner's cross product is not, and as precise
// far from the origin as at it.

#include "geometry_support.hpp"

#include <halfway/renderer/geometry/newell.hpp>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

namespace halfway::renderer {
namespace {

using testing::angle_between;

// What Newell replaces: the cross product of the polygon's first two edges, i.e. the normal of
// its corner at vertex 1.
glm::dvec3 naive_normal(const std::vector<glm::dvec3>& p) {
    return glm::cross(p[1] - p[0], p[2] - p[1]);
}

glm::dmat3 rotation(double radians, glm::dvec3 axis) {
    return glm::dmat3(glm::rotate(glm::dmat4(1.0), radians, axis));
}

std::vector<glm::dvec3> transformed(const std::vector<glm::dvec3>& polygon, const glm::dmat3& r,
                                    glm::dvec3 offset) {
    std::vector<glm::dvec3> out;
    out.reserve(polygon.size());
    for (const glm::dvec3& p : polygon) {
        out.push_back(r * p + offset);
    }
    return out;
}

TEST(Newell, PlanarPolygonGivesTwiceTheAreaAlongTheNormal) {
    // A regular hexagon of circumradius 2, rotated off every axis: area 3 sqrt(3) / 2 * 4.
    std::vector<glm::dvec3> hexagon;
    for (int k = 0; k < 6; ++k) {
        const double a = std::numbers::pi / 3 * k;
        hexagon.push_back({2 * std::cos(a), 2 * std::sin(a), 0});
    }
    const glm::dmat3 r = rotation(0.7, {1, 2, 3});
    const glm::dvec3 m = newell_normal(transformed(hexagon, r, {0.5, -4, 2}));
    EXPECT_NEAR(glm::length(m), 2 * 6 * std::sqrt(3.0), 1e-13);
    EXPECT_LT(angle_between(m, r * glm::dvec3(0, 0, 1)), 1e-15);
    // Clockwise is the other side.
    std::vector<glm::dvec3> reversed(hexagon.rbegin(), hexagon.rend());
    EXPECT_LT(angle_between(newell_normal(reversed), {0, 0, -1}), 1e-15);
}

// A quad's Newell vector is the cross product of its diagonals, planar or not.
TEST(Newell, NonPlanarQuadIsTheCrossOfItsDiagonals) {
    const std::vector<glm::dvec3> quad{{0, 0, 0}, {2, 0, 0.5}, {2, 1, -0.25}, {0, 1.5, 1}};
    const glm::dvec3 expected = glm::cross(quad[2] - quad[0], quad[3] - quad[1]);
    EXPECT_LT(glm::length(newell_normal(quad) - expected), 1e-15);
}

// A crown (vertices alternately above and below a plane, symmetric about it): Newell finds the
// plane's normal exactly, while any single corner is tilted far off it.
TEST(Newell, NonPlanarCrownGivesItsAxis) {
    std::vector<glm::dvec3> crown;
    for (int k = 0; k < 8; ++k) {
        const double a = std::numbers::pi / 4 * k;
        crown.push_back({std::cos(a), std::sin(a), k % 2 == 0 ? 0.3 : -0.3});
    }
    const glm::dmat3 r = rotation(1.1, {-1, 0.5, 2});
    const std::vector<glm::dvec3> tilted = transformed(crown, r, {3, 1, -2});
    const glm::dvec3 axis = r * glm::dvec3(0, 0, 1);
    EXPECT_LT(angle_between(newell_normal(tilted), axis), 1e-14);
    EXPECT_GT(angle_between(naive_normal(tilted), axis), 0.3);
}

struct sliver_errors {
    double newell;
    double naive;
};

// Thin polygons 1 long and 1e-9 high, rotated off every axis and moved off the origin, so that
// every coordinate carries a rounding error of ~1e-16. Tilting a 1e-9 wide strip by 1e-16 at
// one corner turns its plane by ~1e-7, so no method can beat that against the exact normal;
// 1e-6 is the bound for Newell. A corner normal is much worse where the corner is nearly
// straight or its edges are short: there the same 1e-16 is divided by a far smaller sine or
// length.
sliver_errors sliver(const std::vector<glm::dvec3>& flat, const glm::dmat3& r) {
    const std::vector<glm::dvec3> p = transformed(flat, r, {0.3, 0.2, -0.1});
    const glm::dvec3 exact = r * glm::dvec3(0, 0, 1);
    return {angle_between(newell_normal(p), exact), angle_between(naive_normal(p), exact)};
}

const glm::dmat3 sliver_rotations[] = {
    rotation(0.9, {0.3, -0.7, 0.5}),
    rotation(2.1, {1, 1, 1}),
    rotation(0.4, {-0.2, 0.9, 0.1}),
    rotation(2.9, {0.6, 0.1, -0.8}),
};

TEST(Newell, SliverWithANearlyStraightFirstCorner) {
    const double h = 1e-9;
    // A strip with an extra vertex on its long edge, bulging out by 1e-14: the first two edges
    // meet at an angle of 4e-14.
    const std::vector<glm::dvec3> strip{
        {0, 0, 0}, {0.5, -1e-5 * h, 0}, {1, 0, 0}, {1, h, 0}, {0, h, 0}};
    for (const glm::dmat3& r : sliver_rotations) {
        const sliver_errors e = sliver(strip, r);
        std::printf("sliver, nearly straight corner: newell %.3g rad, naive %.3g rad\n", e.newell,
                    e.naive);
        EXPECT_LT(e.newell, 1e-6);
        EXPECT_GT(e.naive, 100 * e.newell);
    }
}

TEST(Newell, SliverWithAShortFirstEdge) {
    const double h = 1e-9;
    // The strip's first corner cut off 1e-14 from the tip: a first edge 1.4e-14 long.
    const std::vector<glm::dvec3> strip{
        {0, 1e-14, 0}, {1e-14, 0, 0}, {1, 0, 0}, {1, h, 0}, {0, h, 0}};
    for (const glm::dmat3& r : sliver_rotations) {
        const sliver_errors e = sliver(strip, r);
        std::printf("sliver, short first edge: newell %.3g rad, naive %.3g rad\n", e.newell,
                    e.naive);
        EXPECT_LT(e.newell, 1e-6);
        EXPECT_GT(e.naive, 20 * e.newell);
    }
}

// On a plain sliver triangle or rectangle Newell is as good as the best possible (the input's
// own rounding, ~1e-7 here); a two-edge cross product happens to be about as good there, which
// is why the cases above need a bad corner to tell them apart.
TEST(Newell, PlainSliversAreWithinTheInputsPrecision) {
    const double h = 1e-9;
    const std::vector<glm::dvec3> triangle{{0, 0, 0}, {1, 0, 0}, {0.5, h, 0}};
    const std::vector<glm::dvec3> rectangle{{0, 0, 0}, {1, 0, 0}, {1, h, 0}, {0, h, 0}};
    for (const glm::dmat3& r : sliver_rotations) {
        EXPECT_LT(sliver(triangle, r).newell, 1e-6);
        EXPECT_LT(sliver(rectangle, r).newell, 1e-6);
        const glm::dvec3 m = newell_normal(transformed(rectangle, r, {0.3, 0.2, -0.1}));
        EXPECT_NEAR(glm::length(m), 2 * h, 2 * h * 1e-6);
    }
}

// Moving a face 1e7 away must not change its normal: the sums run relative to its first vertex.
TEST(Newell, FarFromTheOriginMatchesAtTheOrigin) {
    // Coordinates with few mantissa bits stay exact at the offset: then the result is identical.
    const std::vector<glm::dvec3> exact{
        {0, 0, 0}, {0.75, 0.125, 0.25}, {0.5, 1, -0.5}, {-0.25, 0.625, 0.125}};
    const glm::dvec3 offset{1e7, -1e7, 3e7};
    EXPECT_EQ(newell_normal(transformed(exact, glm::dmat3(1.0), offset)), newell_normal(exact));

    // General coordinates round to ulp(1e7) = 1.9e-9 at the offset, which turns a unit face by
    // about that much: 1e-8 is the bound.
    const glm::dmat3 r = rotation(0.8, {1, -2, 0.5});
    const std::vector<glm::dvec3> near = transformed(exact, r, {0, 0, 0});
    const std::vector<glm::dvec3> far = transformed(exact, r, offset);
    EXPECT_LT(angle_between(newell_normal(far), newell_normal(near)), 1e-8);
    EXPECT_NEAR(glm::length(newell_normal(far)) / glm::length(newell_normal(near)), 1, 1e-8);
}

// Any finite polygon gives a finite result with the right direction.
TEST(Newell, HugeAndTinyCoordinatesNeitherOverflowNorUnderflow) {
    const std::vector<glm::dvec3> unit{{0, 0, 0}, {1, 0, 0}, {1, 1, 0.5}, {0, 1, 0.5}};
    const glm::dvec3 reference = newell_normal(unit);
    for (const double scale : {1e150, 1e300, 1.7e308, 1e-150, 1e-300}) {
        std::vector<glm::dvec3> scaled;
        scaled.reserve(unit.size());
        for (const glm::dvec3& p : unit) {
            scaled.push_back(p * scale);
        }
        const glm::dvec3 m = newell_normal(scaled);
        ASSERT_TRUE(std::isfinite(m.x) && std::isfinite(m.y) && std::isfinite(m.z)) << scale;
        EXPECT_LT(angle_between(m, reference), 1e-15) << scale;
        if (scale == 1e150 || scale == 1e-150) {
            // Representable: then it is twice the area, scaled.
            EXPECT_NEAR(glm::length(m / scale / scale), glm::length(reference), 1e-15);
        }
    }
    // Opposite extremes, where plain differences overflow: x from -1.7e308 to +1.7e308.
    const std::vector<glm::dvec3> wide{{-1.7e308, 0, 0}, {1.7e308, 0, 0}, {1.7e308, 1, 0}};
    const glm::dvec3 m = newell_normal(wide);
    ASSERT_TRUE(std::isfinite(m.z));
    EXPECT_LT(angle_between(m, {0, 0, 1}), 1e-15);
}

TEST(Newell, DegeneratePolygonsGiveZero) {
    EXPECT_EQ(newell_normal(std::vector<glm::dvec3>{}), glm::dvec3(0.0));
    EXPECT_EQ(newell_normal(std::vector<glm::dvec3>{{1, 2, 3}, {4, 5, 6}}), glm::dvec3(0.0));
    EXPECT_EQ(newell_normal(std::vector<glm::dvec3>{{1, 2, 3}, {1, 2, 3}, {1, 2, 3}}),
              glm::dvec3(0.0));
    EXPECT_EQ(newell_normal(std::vector<glm::dvec3>{{0, 0, 0}, {1, 2, 3}, {2, 4, 6}}),
              glm::dvec3(0.0));
}

} // namespace
} // namespace halfway::renderer
