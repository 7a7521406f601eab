// Face triangulation: convex faces must be the protocol's fan, concave ones must cover exactly
// the face with triangles that face its way, and nothing may hang or crash on bad input.

#include <halfway/renderer/geometry/newell.hpp>
#include <halfway/renderer/geometry/triangulate.hpp>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <vector>

namespace halfway::renderer {
namespace {

using polygon2 = std::vector<glm::dvec2>;

double shoelace(const polygon2& p) {
    double twice = 0;
    for (std::size_t k = 0; k < p.size(); ++k) {
        const glm::dvec2 a = p[k];
        const glm::dvec2 b = p[(k + 1) % p.size()];
        twice += a.x * b.y - a.y * b.x;
    }
    return twice / 2;
}

// Even-odd rule; the centroids tested are strictly inside their triangles, so boundary cases
// do not arise for a correct triangulation.
bool inside(const polygon2& p, glm::dvec2 q) {
    bool in = false;
    for (std::size_t k = 0, j = p.size() - 1; k < p.size(); j = k++) {
        if ((p[k].y > q.y) != (p[j].y > q.y) &&
            q.x < (p[j].x - p[k].x) * (q.y - p[k].y) / (p[j].y - p[k].y) + p[k].x) {
            in = !in;
        }
    }
    return in;
}

polygon2 reversed(polygon2 p) {
    return {p.rbegin(), p.rend()};
}

polygon2 l_shape() {
    return {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
}

polygon2 star(int points) {
    polygon2 out;
    for (int k = 0; k < 2 * points; ++k) {
        const double a = std::numbers::pi * k / points;
        const double r = k % 2 == 0 ? 1 : 0.4;
        out.push_back({r * std::cos(a), r * std::sin(a)});
    }
    return out;
}

// A bar with `teeth` triangular notches along its top: 2 teeth + 2 vertices, teeth reflex ones.
polygon2 comb(int teeth) {
    polygon2 out{{0, 0}, {static_cast<double>(teeth), 0}};
    for (int k = teeth; k > 0; --k) {
        out.push_back({static_cast<double>(k), 3});
        out.push_back({k - 0.5, 1});
    }
    return out;
}

// A U with square notches and extra vertices in the middle of straight edges (collinear).
polygon2 collinear_u() {
    return {{0, 0}, {1, 0}, {2, 0},   {3, 0}, {3, 1}, {3, 2}, {3, 3}, {2, 3},
            {2, 2}, {2, 1}, {1.5, 1}, {1, 1}, {1, 2}, {1, 3}, {0, 3}, {0, 1.5}};
}

struct embedded {
    std::vector<glm::dvec3> points;
    glm::dmat3 rotation;
    glm::dvec3 offset;
};

// The 2D polygon in a tilted plane away from the origin.
embedded embed(const polygon2& p, double angle, glm::dvec3 axis, glm::dvec3 offset) {
    embedded out{{}, glm::dmat3(glm::rotate(glm::dmat4(1.0), angle, axis)), offset};
    for (const glm::dvec2& q : p) {
        out.points.push_back(out.rotation * glm::dvec3(q, 0) + offset);
    }
    return out;
}

struct tilt {
    double angle;
    glm::dvec3 axis;
    glm::dvec3 offset;
};

const tilt tilts[] = {
    {0, {0, 0, 1}, {0, 0, 0}},
    {0.7, {1, 2, 3}, {5, -3, 2}},
    {std::numbers::pi / 2, {1, 0, 0}, {0, 0, 0}}, // the xz-plane, normal -y
    {std::numbers::pi / 2, {0, 1, 0}, {0, 7, 0}}, // the yz-plane, normal +x
    {2.5, {-1, 0.3, 0.2}, {1e3, 2e3, -4e3}},
};

void expect_covers(const polygon2& shape, const std::string& name) {
    const double area = std::abs(shoelace(shape));
    const double sign = shoelace(shape) > 0 ? 1 : -1;
    for (const tilt& t : tilts) {
        SCOPED_TRACE(name + ", tilt " + std::to_string(t.angle));
        const embedded e = embed(shape, t.angle, t.axis, t.offset);
        const glm::dvec3 normal = sign * (e.rotation * glm::dvec3(0, 0, 1));
        // Both ways of passing the normal: the polygon's own, and the opposite one.
        for (const glm::dvec3 given : {newell_normal(e.points), -normal}) {
            const std::vector<local_triangle> tris = triangulate_polygon(e.points, given);
            ASSERT_EQ(tris.size(), shape.size() - 2);
            double sum = 0;
            for (const local_triangle& t3 : tris) {
                ASSERT_LT(std::max({t3[0], t3[1], t3[2]}), shape.size());
                const glm::dvec3 a = e.points[t3[0]], b = e.points[t3[1]], c = e.points[t3[2]];
                const glm::dvec3 cross = glm::cross(b - a, c - a);
                // Wound like the polygon: same side as its counter-clockwise normal.
                EXPECT_GT(glm::dot(cross, normal), 0);
                sum += glm::length(cross) / 2;
                const glm::dvec3 centroid = (a + b + c) / 3.0 - e.offset;
                const glm::dvec3 flat = glm::transpose(e.rotation) * centroid;
                EXPECT_TRUE(inside(shape, {flat.x, flat.y}));
            }
            // The pieces add up to the face, neither overlapping nor leaving holes.
            EXPECT_NEAR(sum / area, 1, 1e-12);
        }
    }
}

TEST(Triangulate, ConvexPolygonIsTheFan) {
    polygon2 hexagon;
    for (int k = 0; k < 6; ++k) {
        hexagon.push_back({std::cos(k * std::numbers::pi / 3), std::sin(k * std::numbers::pi / 3)});
    }
    const polygon2 square_with_midpoints{{0, 0}, {0.5, 0}, {1, 0}, {1, 1}, {0.5, 1}, {0, 1}};
    const polygon2 repeated_point{{0, 0}, {1, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (const polygon2& shape : {hexagon, reversed(hexagon), square_with_midpoints, repeated_point,
                                  polygon2{{0, 0}, {3, 0}, {3, 1}, {0, 1}}}) {
        for (const tilt& t : tilts) {
            const embedded e = embed(shape, t.angle, t.axis, t.offset);
            EXPECT_TRUE(is_convex_polygon(e.points, newell_normal(e.points)));
            const std::vector<local_triangle> tris =
                triangulate_polygon(e.points, newell_normal(e.points));
            ASSERT_EQ(tris.size(), shape.size() - 2);
            for (std::uint32_t i = 1; i + 1 < shape.size(); ++i) {
                EXPECT_EQ(tris[i - 1], (local_triangle{0, i, i + 1}));
            }
        }
    }
}

TEST(Triangulate, ConcaveAndSelfOverlappingShapesAreNotConvex) {
    for (const polygon2& shape : {l_shape(), star(5), comb(3), collinear_u()}) {
        const embedded e = embed(shape, 0.7, {1, 2, 3}, {0, 0, 0});
        EXPECT_FALSE(is_convex_polygon(e.points, newell_normal(e.points)));
    }
    // A pentagram turns the same way at every corner but winds around twice.
    polygon2 pentagram;
    for (int k = 0; k < 5; ++k) {
        const double a = 4 * std::numbers::pi * k / 5;
        pentagram.push_back({std::cos(a), std::sin(a)});
    }
    const embedded e = embed(pentagram, 0, {0, 0, 1}, {0, 0, 0});
    EXPECT_FALSE(is_convex_polygon(e.points, {0, 0, 1}));
    EXPECT_LE(triangulate_polygon(e.points, {0, 0, 1}).size(), 3u);
    // A spike that doubles back along its own line.
    const std::vector<glm::dvec3> spike{{0, 0, 0}, {2, 0, 0}, {1, 0, 0}, {1, 1, 0}};
    EXPECT_FALSE(is_convex_polygon(spike, {0, 0, 1}));
}

TEST(Triangulate, LShape) {
    expect_covers(l_shape(), "L");
    expect_covers(reversed(l_shape()), "L clockwise");
}

TEST(Triangulate, Star) {
    expect_covers(star(5), "star 5");
    expect_covers(reversed(star(7)), "star 7 clockwise");
}

TEST(Triangulate, CombWithManyNotches) {
    expect_covers(comb(20), "comb 20");
    expect_covers(reversed(comb(127)), "comb 127 clockwise"); // 256 vertices, the face limit
}

TEST(Triangulate, CollinearVertices) {
    expect_covers(collinear_u(), "U");
    expect_covers(reversed(collinear_u()), "U clockwise");
}

// Random simple polygons: star-shaped around the origin (angles sorted, every gap below pi),
// with random radii, either winding, tilted and moved off the origin.
TEST(Triangulate, RandomStarShapedPolygons) {
    std::mt19937 random(11);
    std::uniform_real_distribution<double> unit(0, 1);
    int tested = 0;
    while (tested < 300) {
        const int n = 4 + static_cast<int>(unit(random) * 60);
        std::vector<double> angles(n);
        for (double& a : angles) {
            a = unit(random) * 2 * std::numbers::pi;
        }
        std::sort(angles.begin(), angles.end());
        double gap = angles.front() + 2 * std::numbers::pi - angles.back();
        for (int k = 1; k < n; ++k) {
            gap = std::max(gap, angles[k] - angles[k - 1]);
        }
        if (gap >= 0.99 * std::numbers::pi) {
            continue; // the origin would not see every edge: possibly not simple
        }
        polygon2 shape;
        for (const double a : angles) {
            const double r = 0.1 + unit(random);
            shape.push_back({r * std::cos(a), r * std::sin(a)});
        }
        if (unit(random) < 0.5) {
            shape = reversed(shape);
        }
        expect_covers(shape, "random " + std::to_string(tested));
        ++tested;
    }
}

// Degenerate input has no right answer, but must come back, quickly, with at most n - 2
// triangles of valid, distinct indices.
void expect_sane(const std::vector<glm::dvec3>& p, glm::dvec3 normal) {
    const std::vector<local_triangle> tris = triangulate_polygon(p, normal);
    EXPECT_LE(tris.size(), p.size() < 3 ? 0 : p.size() - 2);
    for (const local_triangle& t : tris) {
        EXPECT_LT(std::max({t[0], t[1], t[2]}), p.size());
        EXPECT_TRUE(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
    }
}

TEST(Triangulate, DegenerateInputTerminates) {
    const std::vector<glm::dvec3> collinear{{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}, {1, 1, 1}};
    expect_sane(collinear, {0, 0, 1});
    expect_sane(collinear, {0, 0, 0});
    expect_sane(std::vector<glm::dvec3>(7, glm::dvec3(1, 2, 3)), {0, 1, 0});
    expect_sane({{0, 0, 0}, {1, 0, 0}, {1, 0, 0}, {1, 1, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 0}},
                {0, 0, 1});
    expect_sane({{0, 0, 0}, {1, 1, 0}, {1, 0, 0}, {0, 1, 0}}, {0, 0, 1}); // bow tie
    expect_sane({{0, 0, 0}, {1, 0, 0}}, {0, 0, 1});
    expect_sane({}, {0, 0, 1});
    const double nan = std::nan("");
    expect_sane({{0, 0, 0}, {2, 0, 0}, {1, 1, 0}, {1, 3, 0}, {0, 1, 0}}, {nan, nan, nan});
    std::mt19937 random(7);
    std::uniform_real_distribution<double> coordinate(-1, 1);
    for (int trial = 0; trial < 50; ++trial) {
        std::vector<glm::dvec3> garbage;
        garbage.reserve(40);
        for (int k = 0; k < 40; ++k) {
            garbage.push_back({coordinate(random), coordinate(random), 0.01 * coordinate(random)});
        }
        expect_sane(garbage, newell_normal(garbage));
    }
}

} // namespace
} // namespace halfway::renderer
