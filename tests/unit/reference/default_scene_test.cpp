// The default scene (protocol/default_scene.json), by hand: a gold sphere of radius 1 at the
// origin, the camera at (0, 0, 3), one red point light at (1, 2, 3) with I_a = I_d = I_s =
// (1, 0, 0), attenuation [1, 0, 0], no global ambient. Material: k_a = 0.2, k_d = (1, 0.8, 0),
// k_s = 1, shininess 100. Red light on gold: green and blue are always 0.

#include "reference_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace halfway::test {
namespace {

protocol::scene default_scene() {
    return parse_reference_scene(protocol::default_scene_json());
}

const glm::dvec3 light_world{1, 2, 3};
const glm::dvec3 eye_world{0, 0, 3};

TEST(ReferenceDefaultScene, ViewIsTheCameraTranslation) {
    // LookAt from (0, 0, 3) to the origin, up +y: no rotation, a translation by -3 along z.
    const glm::dmat4 view = reference_view(default_scene().view);
    for (int column = 0; column < 4; ++column) {
        for (int row = 0; row < 4; ++row) {
            const double expected = column == 3 && row == 2 ? -3.0 : (column == row ? 1.0 : 0.0);
            EXPECT_EQ(view[column][row], expected) << "column " << column << " row " << row;
        }
    }
}

TEST(ReferenceDefaultScene, LightInEyeSpace) {
    const protocol::scene scene = default_scene();
    const auto lights = reference_lights(scene);
    ASSERT_EQ(lights.size(), 1u);
    EXPECT_EQ(lights[0].position, glm::dvec4(1, 2, 0, 1)); // (1, 2, 3) - (0, 0, 3)
    EXPECT_FALSE(lights[0].spot_direction);
    EXPECT_FALSE(lights[0].directional);
    EXPECT_EQ(lights[0].source, &scene.lights[0]);
}

TEST(ReferenceDefaultScene, VertexFacingTheLight) {
    // The sphere point towards the light: p = n = (1, 2, 3) / sqrt(14), so L = n and N.L = 1.
    const double s14 = std::sqrt(14.0);
    const glm::dvec3 p{1 / s14, 2 / s14, 3 / s14};
    // H bisects L (= n) and V = (eye - p) / |eye - p|: N.H = cos(alpha / 2) with
    // cos(alpha) = n.(eye - p) / |eye - p| = (9 / sqrt(14) - 1) / sqrt(10 - 18 / sqrt(14)).
    const double cos_alpha = (9 / s14 - 1) / std::sqrt(10 - 18 / s14);
    const double n_dot_h = std::sqrt((1 + cos_alpha) / 2); // about 0.8992
    const double spec = std::pow(n_dot_h, 100);            // about 2.4e-5
    // red: ambient 1 * 0.2 + diffuse 1 * 1 * 1 + spec * 1 * 1; green, blue: 0.
    const protocol::scene scene = default_scene();
    EXPECT_TRUE(colour_near(colour_at(scene, p, p, false), {0.2 + 1 + spec, 0, 0, 1}));
    EXPECT_TRUE(colour_near(colour_at(scene, p, p), {1, 0, 0, 1}));
}

TEST(ReferenceDefaultScene, VertexFacingAway) {
    // p = n = -(1, 2, 3) / sqrt(14): N.L = -1, so no diffuse and no specular; only the light's
    // ambient 1 * 0.2 in red.
    const double s14 = std::sqrt(14.0);
    const glm::dvec3 p{-1 / s14, -2 / s14, -3 / s14};
    const protocol::scene scene = default_scene();
    EXPECT_TRUE(colour_near(colour_at(scene, p, p, false), {0.2, 0, 0, 1}));
    EXPECT_TRUE(colour_near(colour_at(scene, p, p), {0.2, 0, 0, 1}));
    EXPECT_EQ(reference_channel(colour_at(scene, p, p).r), 51); // 0.2 * 255 = 51
}

TEST(ReferenceDefaultScene, HighlightVertexWhereNEqualsH) {
    // The highlight: the sphere point whose normal n is the bisector of the directions to the
    // light and to the eye. Found by fixed-point iteration n <- normalize(l(n) + v(n)).
    glm::dvec3 n = glm::normalize(light_world + eye_world);
    for (int i = 0; i < 200; ++i) {
        n = glm::normalize(glm::normalize(light_world - n) + glm::normalize(eye_world - n));
    }
    const glm::dvec3 l = glm::normalize(light_world - n);
    const glm::dvec3 h = glm::normalize(l + glm::normalize(eye_world - n));
    ASSERT_LT(glm::length(h - n), 1e-14); // converged: N = H, so spec = 1^100 = 1
    // red: ambient 0.2 + diffuse N.L + specular 1.
    const protocol::scene scene = default_scene();
    EXPECT_TRUE(
        colour_near(colour_at(scene, n, n, false), {0.2 + glm::dot(n, l) + 1, 0, 0, 1}, 1e-12));
    EXPECT_TRUE(colour_near(colour_at(scene, n, n), {1, 0, 0, 1}));
}

TEST(ReferenceDefaultScene, ShadeEyeAgreesWithVertexColourAndIgnoresNormalLength) {
    // The same point in eye space (the view is a translation by -3 in z), with N three times long.
    const double s14 = std::sqrt(14.0);
    const glm::dvec3 p{1 / s14, 2 / s14, 3 / s14};
    const protocol::scene scene = default_scene();
    const glm::dvec4 from_vertex = colour_at(scene, p, p, false);
    const glm::dvec4 from_eye = reference_shade_eye(scene, scene.objects[0].surface,
                                                    p - glm::dvec3(0, 0, 3), 3.0 * p, false);
    EXPECT_TRUE(colour_near(from_eye, from_vertex, 1e-15));
}

} // namespace
} // namespace halfway::test
