// The normal matrix: lit surfaces must stay lit from the right side under any affine
// transform, including the ones that stretch, mirror or flatten.

#include "geometry_support.hpp"

#include <halfway/renderer/geometry/normal_matrix.hpp>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <cmath>

namespace halfway::renderer {
namespace {

using testing::angle_between;

double largest_entry(const glm::dmat3& m) {
    double big = 0;
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) {
            big = std::max(big, std::abs(m[c][r]));
        }
    }
    return big;
}

glm::dmat3 rotation(double radians, glm::dvec3 axis) {
    return glm::dmat3(glm::rotate(glm::dmat4(1.0), radians, axis));
}

// A surface point's normal n and two tangents t1, t2 (n = t1 x t2, so n is the outward side
// of the counter-clockwise pair): after the transform the normal must be perpendicular to
// both transformed tangents and on the side of their cross product (the transformed surface
// is still wound the same way, and that winding still marks its outside when det M > 0; when
// det M < 0 the mirrored surface's outside is the side opposite the cross product of the
// mirrored tangents, which is what (M^-1)^T gives).
void expect_correct(const glm::dmat3& m, glm::dvec3 t1, glm::dvec3 t2) {
    const glm::dvec3 n = glm::cross(t1, t2);
    const glm::dvec3 mapped = normal_matrix(m) * n;
    const glm::dvec3 a = glm::normalize(m * t1);
    const glm::dvec3 b = glm::normalize(m * t2);
    const glm::dvec3 unit = glm::normalize(mapped);
    // Float-level directions are all the shader needs; 1e-12 is far tighter.
    EXPECT_NEAR(glm::dot(unit, a), 0, 1e-12);
    EXPECT_NEAR(glm::dot(unit, b), 0, 1e-12);
    const glm::dvec3 reference = glm::transpose(glm::inverse(m)) * n;
    EXPECT_LT(angle_between(mapped, reference), 1e-12);
    const double side = glm::determinant(m) > 0 ? 1 : -1;
    EXPECT_GT(side * glm::dot(mapped, glm::cross(a, b)), 0);
}

TEST(NormalMatrix, NonUniformScale) {
    const glm::dmat3 m = rotation(0.4, {1, 1, 0}) *
                         glm::dmat3(glm::scale(glm::dmat4(1.0), {1e3, 1e-3, 1})) *
                         rotation(1.2, {0, 1, 2});
    expect_correct(m, {1, 0, 0}, {0, 1, 0});
    expect_correct(m, {0.3, -0.2, 0.9}, {1, 2, 3});
    const double big = largest_entry(normal_matrix(m));
    EXPECT_GE(big, 0.5);
    EXPECT_LT(big, 1.0);
}

// A mirrored sphere must still be lit on its outside: the normal of a mirrored outward face
// still points out of the mirrored surface.
TEST(NormalMatrix, MirroringKeepsNormalsOutward) {
    const glm::dmat3 mirror = glm::dmat3(glm::scale(glm::dmat4(1.0), {-1, 2, 0.5}));
    expect_correct(mirror, {0, 1, 0}, {0, 0, 1});
    expect_correct(mirror * rotation(0.8, {1, -1, 2}), {1, 2, 0}, {0, 1, 1});
    // The point (1, 0, 0) of a unit sphere has outward normal (1, 0, 0); mirrored it lies at
    // (-1, 0, 0) and its outward normal there is (-1, 0, 0).
    const glm::dvec3 n = normal_matrix(mirror) * glm::dvec3(1, 0, 0);
    EXPECT_LT(angle_between(n, {-1, 0, 0}), 1e-15);
    // Whereas the bare cofactor matrix (det * inverse transpose) would point it inward.
    const glm::dmat3 cofactor = glm::determinant(mirror) * glm::transpose(glm::inverse(mirror));
    EXPECT_LT(glm::dot(cofactor * glm::dvec3(1, 0, 0), n), 0);
}

// Flattening a sphere onto the xy-plane (scale z by 0) leaves a disc whose normals are +-z:
// the cofactor matrix gives exactly that where no inverse exists.
TEST(NormalMatrix, SingularScaleGivesTheCofactorDirection) {
    const glm::dmat3 flat = glm::dmat3(glm::scale(glm::dmat4(1.0), {2, 3, 0}));
    const glm::dmat3 nm = normal_matrix(flat);
    EXPECT_LT(angle_between(nm * glm::dvec3(0.3, 0.4, 0.5), {0, 0, 1}), 1e-15);
    EXPECT_LT(angle_between(nm * glm::dvec3(0.3, 0.4, -0.5), {0, 0, -1}), 1e-15);
    // A normal lying in the plane is squashed to zero: the lighting's defined fallback.
    EXPECT_EQ(nm * glm::dvec3(1, 0, 0), glm::dvec3(0.0));
    const double big = largest_entry(nm);
    EXPECT_GE(big, 0.5);
    EXPECT_LT(big, 1.0);
    // Rotated after flattening, the direction follows the plane.
    const glm::dmat3 r = rotation(0.6, {1, 0, 1});
    EXPECT_LT(
        angle_between(normal_matrix(r * flat) * glm::dvec3(0.1, 0.2, 0.7), r * glm::dvec3(0, 0, 1)),
        1e-15);
}

TEST(NormalMatrix, RankOneOrLessGivesZero) {
    EXPECT_EQ(normal_matrix(glm::dmat3(0.0)), glm::dmat3(0.0));
    EXPECT_EQ(normal_matrix(glm::dmat3(glm::scale(glm::dmat4(1.0), {5, 0, 0}))), glm::dmat3(0.0));
}

// Entries scaled into [0.5, 1) whatever the transform's magnitude, so a float conversion can
// neither overflow (scale 1e30 gives cofactors near 1e60) nor flush to zero (1e-30).
TEST(NormalMatrix, EntriesAreScaledIntoHalfToOne) {
    const glm::dmat3 r = rotation(0.3, {1, 2, 3});
    for (const double s : {1.0, 1e30, 1e-30, 1e200, 1e-200, 3.0}) {
        const glm::dmat3 m = s * r;
        const glm::dmat3 nm = normal_matrix(m);
        const double big = largest_entry(nm);
        EXPECT_GE(big, 0.5) << s;
        EXPECT_LT(big, 1.0) << s;
        // Still a rotation's inverse transpose (itself), up to the positive factor.
        EXPECT_LT(angle_between(nm * glm::dvec3(0, 0, 1), r * glm::dvec3(0, 0, 1)), 1e-15) << s;
    }
    // Uniform scale 2: exactly the rotation, times a power of two.
    const glm::dmat3 nm = normal_matrix(glm::dmat3(2.0));
    EXPECT_EQ(nm, glm::dmat3(0.5));
}

} // namespace
} // namespace halfway::renderer
