#include <halfway/protocol/transform.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace {

namespace protocol = halfway::protocol;

glm::dvec3 apply(const glm::dmat4& m, glm::dvec3 p) {
    return glm::dvec3(m * glm::dvec4(p, 1.0));
}

TEST(Transform, StepsComposeLikeSuccessiveOpenGlCalls) {
    // glTranslate(1,0,0); glRotate(90, z); glScale(2,1,1): a point is scaled first, then
    // rotated, then moved: (1,0,0) -> (2,0,0) -> (0,2,0) -> (1,2,0).
    const std::vector<protocol::transform_step> steps{protocol::translate_step{{1, 0, 0}},
                                                      protocol::rotate_step{90, {0, 0, 1}},
                                                      protocol::scale_step{{2, 1, 1}}};
    const glm::dvec3 p = apply(protocol::compose(steps), {1, 0, 0});
    EXPECT_EQ(p, glm::dvec3(1, 2, 0)); // exact: the 90 degree rotation has no residue
}

TEST(Transform, NoStepsIsTheIdentity) {
    EXPECT_EQ(protocol::compose({}), glm::dmat4(1.0));
}

TEST(Transform, RightAnglesAreExact) {
    for (double angle : {90.0, 180.0, 270.0, -90.0, 360.0, 450.0, 3600.0 + 90.0}) {
        const glm::dmat4 r = protocol::rotation_degrees(angle, {0, 0, 1});
        for (int c = 0; c < 4; ++c) {
            for (int row = 0; row < 4; ++row) {
                const double v = r[c][row];
                EXPECT_TRUE(v == 0 || v == 1 || v == -1) << angle << " " << c << row << " " << v;
            }
        }
    }
    EXPECT_EQ(apply(protocol::rotation_degrees(90, {0, 1, 0}), {1, 0, 0}), glm::dvec3(0, 0, -1));
}

TEST(Transform, RotationMatchesTheGlRotateFormulaOffAxis) {
    const glm::dvec3 axis = glm::normalize(glm::dvec3(1, 2, 3));
    const glm::dmat4 r = protocol::rotation_degrees(37, glm::dvec3(1, 2, 3) * 5.0);
    // Rodrigues: v' = v cos + (a x v) sin + a (a . v)(1 - cos), independent of the matrix code.
    const double t = 37 * M_PI / 180;
    const glm::dvec3 v(0.3, -1.2, 2.5);
    const glm::dvec3 expected = v * std::cos(t) + glm::cross(axis, v) * std::sin(t) +
                                axis * glm::dot(axis, v) * (1 - std::cos(t));
    const glm::dvec3 got = apply(r, v);
    EXPECT_NEAR(got.x, expected.x, 1e-14);
    EXPECT_NEAR(got.y, expected.y, 1e-14);
    EXPECT_NEAR(got.z, expected.z, 1e-14);
}

TEST(Transform, SinCosInDegreesReducesWithoutLoss) {
    // 1e9 + 30 degrees is 30 degrees exactly (1e9 is a multiple of 360); converting 1e9 + 30 to
    // radians first would leave an error of about 1e9 * 1e-16 rad.
    const glm::dvec2 sc = protocol::sin_cos_degrees(1e9 * 360 + 30);
    EXPECT_NEAR(sc.x, 0.5, 2.3e-16); // one rounding step: half an ulp of values near 1
    EXPECT_NEAR(sc.y, std::sqrt(3.0) / 2, 2.3e-16);
    const glm::dvec2 minus = protocol::sin_cos_degrees(-30);
    EXPECT_NEAR(minus.x, -0.5, 2.3e-16);
}

TEST(Transform, UnitDirectionSurvivesExtremeLengths) {
    for (double scale : {1e-300, 1e-160, 1.0, 1e160, 1e300}) {
        const auto u = protocol::unit_direction(glm::dvec3(3, 4, 0) * scale);
        ASSERT_TRUE(u.has_value()) << scale;
        EXPECT_NEAR(u->x, 0.6, 1e-15) << scale;
        EXPECT_NEAR(u->y, 0.8, 1e-15) << scale;
    }
    EXPECT_FALSE(protocol::unit_direction(glm::dvec3(0)).has_value());
    EXPECT_FALSE(protocol::unit_direction(glm::dvec3(-0.0, 0, 0)).has_value());
    // glm::normalize squares 1e-300 to 0 and divides by it: the reason unit_direction exists.
    EXPECT_FALSE(std::isfinite(glm::normalize(glm::dvec3(3e-300, 4e-300, 0)).x));
}

} // namespace
