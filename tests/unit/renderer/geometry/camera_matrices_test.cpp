// Camera matrices: where things land on screen and in the depth buffer.

#include <halfway/renderer/geometry/camera_matrices.hpp>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <cmath>

namespace halfway::renderer {
namespace {

glm::dvec3 apply(const glm::dmat4& m, glm::dvec3 p) {
    const glm::dvec4 q = m * glm::dvec4(p, 1);
    return glm::dvec3(q) / q.w;
}

double max_difference(const glm::dmat4& a, const glm::dmat4& b) {
    double d = 0;
    for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 4; ++r) {
            d = std::max(d, std::abs(a[c][r] - b[c][r]));
        }
    }
    return d;
}

TEST(LookAt, EyeToOriginAndTargetOntoMinusZ) {
    const glm::dvec3 eye{3, -2, 5};
    const glm::dvec3 at{-1, 4, 0.5};
    const glm::dmat4 view = look_at(eye, at, {0, 1, 0});
    EXPECT_LT(glm::length(apply(view, eye)), 1e-15);
    const glm::dvec3 target = apply(view, at);
    EXPECT_NEAR(target.x, 0, 1e-14);
    EXPECT_NEAR(target.y, 0, 1e-14);
    EXPECT_NEAR(target.z, -glm::length(at - eye), 1e-14);
    // Up stays up: a point above the target is above it on screen.
    EXPECT_GT(apply(view, at + glm::dvec3(0, 1, 0)).y, 0);
    EXPECT_LT(max_difference(view, glm::lookAt(eye, at, glm::dvec3(0, 1, 0))), 1e-15);
    // The default camera is a plain translation by -3 along z.
    EXPECT_EQ(look_at({0, 0, 3}, {0, 0, 0}, {0, 1, 0}),
              glm::translate(glm::dmat4(1.0), glm::dvec3(0, 0, -3)));
}

TEST(LookAt, TinyAndHugeViewVectorsStayFinite) {
    // The parser accepts any at - eye that is not rounding noise; glm::normalize would square
    // 1e-200 to 0 here and return inf.
    for (double scale : {1e-200, 1e200}) {
        const glm::dmat4 view = look_at({0, 0, scale}, {0, 0, 0}, {0, scale, 0});
        for (int c = 0; c < 4; ++c) {
            for (int r = 0; r < 4; ++r) {
                EXPECT_TRUE(std::isfinite(view[c][r])) << scale;
            }
        }
        EXPECT_EQ(view[0][0], 1.0) << scale;
        EXPECT_EQ(view[2][2], 1.0) << scale;
    }
}

protocol::camera perspective(double fovy, double near_plane, double far_plane) {
    protocol::camera c;
    c.fovy = fovy;
    c.near_plane = near_plane;
    c.far_plane = far_plane;
    return c;
}

protocol::camera orthographic(double l, double r, double b, double t, double n, double f) {
    protocol::camera c;
    c.projection = protocol::projection_kind::orthographic;
    c.left = l;
    c.right = r;
    c.bottom = b;
    c.top = t;
    c.near_plane = n;
    c.far_plane = f;
    return c;
}

// Reversed Z: the near plane at depth 1, the far plane at 0, anywhere on screen. 1e-12 covers
// the rounding of n f / (f - n) and the divide for planes up to 1e4 apart.
TEST(Projection, PerspectiveIsReversedZ) {
    for (const auto& [n, f] : {std::pair{0.1, 100.0}, std::pair{1.0, 2.0}, std::pair{0.01, 1e4}}) {
        const glm::dmat4 p = projection_matrix(perspective(60, n, f), 1.5);
        for (const glm::dvec2 xy : {glm::dvec2(0, 0), glm::dvec2(0.3, -0.2)}) {
            EXPECT_NEAR(apply(p, {xy * n, -n}).z, 1, 1e-12);
            EXPECT_NEAR(apply(p, {xy * f, -f}).z, 0, 1e-12);
        }
        const double mid = apply(p, {0, 0, -(n + f) / 2}).z;
        EXPECT_GT(mid, 0);
        EXPECT_LT(mid, 1);
        // Nearer is greater (GL_GREATER depth test).
        EXPECT_GT(apply(p, {0, 0, -1.1 * n}).z, apply(p, {0, 0, -1.2 * n}).z);
    }
    // The frustum's top edge at fovy / 2 lands on y = 1, its right edge on x = 1.
    const glm::dmat4 p = projection_matrix(perspective(90, 0.1, 100), 2);
    EXPECT_NEAR(apply(p, {0, 5, -5}).y, 1, 1e-15);
    EXPECT_NEAR(apply(p, {10, 0, -5}).x, 1, 1e-15);
}

TEST(Projection, OrthographicIsReversedZ) {
    const glm::dmat4 p = projection_matrix(orthographic(-2, 4, -1, 3, 0.5, 20), 1);
    EXPECT_NEAR(apply(p, {1, 1, -0.5}).z, 1, 1e-12);
    EXPECT_NEAR(apply(p, {-2, 3, -20}).z, 0, 1e-12);
    const glm::dvec3 corner = apply(p, {-2, -1, -3});
    EXPECT_NEAR(corner.x, -1, 1e-15);
    EXPECT_NEAR(corner.y, -1, 1e-15);
    const glm::dvec3 other = apply(p, {4, 3, -3});
    EXPECT_NEAR(other.x, 1, 1e-15);
    EXPECT_NEAR(other.y, 1, 1e-15);
}

TEST(Projection, GlConventionMatchesGlm) {
    const double fovy = 45;
    const glm::dmat4 mine = gl_projection_matrix(perspective(fovy, 0.1, 100), 16.0 / 9.0);
    const glm::dmat4 theirs = glm::perspective(glm::radians(fovy), 16.0 / 9.0, 0.1, 100.0);
    EXPECT_LT(max_difference(mine, theirs), 1e-13);
    const glm::dmat4 ortho = gl_projection_matrix(orthographic(-2, 4, -1, 3, 0.5, 20), 1);
    EXPECT_LT(max_difference(ortho, glm::ortho(-2.0, 4.0, -1.0, 3.0, 0.5, 20.0)), 1e-15);
    // And the classic depth range: -1 at near, +1 at far.
    EXPECT_NEAR(apply(mine, {0, 0, -0.1}).z, -1, 1e-12);
    EXPECT_NEAR(apply(mine, {0, 0, -100}).z, 1, 1e-12);
}

} // namespace
} // namespace halfway::renderer
