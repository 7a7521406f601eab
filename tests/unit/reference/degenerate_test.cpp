// The degenerate cases of docs/protocol.md section 3, by hand, and clamping. Every result must be
// finite. Camera at (0, 0, 3) unless said.

#include "reference_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace halfway::test {
namespace {

const glm::dvec3 origin{0, 0, 0};
const glm::dvec3 plus_x{1, 0, 0};
const glm::dvec3 plus_z{0, 0, 1};
const glm::dvec3 minus_z{0, 0, -1};

TEST(ReferenceDegenerate, LightExactlyAtTheVertex) {
    // A point light at the vertex: L = N. With N = +z: N.L = 1, V = +z (towards the camera), so
    // H = N and spec = 1. k_d = (0.5, 0, 0), k_s = (0, 0.25, 0).
    scene_parts parts;
    parts.lights = R"([{"position": [0, 0, 0, 1]}])";
    parts.material = R"({"ambient": [0, 0, 0], "diffuse": [0.5, 0, 0], "specular": [0, 0.25, 0],
                         "shininess": 10})";
    const auto scene = make_scene(parts);
    EXPECT_TRUE(colour_near(colour_at(scene, origin, plus_z), {0.5, 0.25, 0, 1}));
    // N = +x: still L = N, N.L = 1; H = (1, 0, 1) / sqrt(2), N.H = 1 / sqrt(2), spec = 1/32.
    EXPECT_TRUE(colour_near(colour_at(scene, origin, plus_x), {0.5, 0.25 / 32, 0, 1}));
    // Almost at the vertex, within 1e-12 * max(|P|, 1) = 3e-12: still L = N.
    parts.lights = R"([{"position": [1e-12, 0, 0, 1]}])";
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), origin, plus_z), {0.5, 0.25, 0, 1}));
    // Further away it is an ordinary light again: from +x, N = +z gives N.L = 0.
    parts.lights = R"([{"position": [1e-9, 0, 0, 1]}])";
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), origin, plus_z), {0, 0, 0, 1}, 1e-9));
}

TEST(ReferenceDegenerate, LightAtTheVertexWithoutConstantAttenuation) {
    // kc = 0 and d = 0: 1 / (kq d^2) has no value; the result is still finite, and clamps to 1
    // wherever the light adds something.
    scene_parts parts;
    parts.lights = R"([{"position": [0, 0, 0, 1], "attenuation": [0, 0, 1]}])";
    parts.material = R"({"ambient": [0, 0, 0], "diffuse": [0.5, 0, 0], "specular": [0, 0, 0]})";
    const auto scene = make_scene(parts);
    EXPECT_TRUE(all_finite(colour_at(scene, origin, plus_z, false)));
    EXPECT_TRUE(colour_near(colour_at(scene, origin, plus_z), {1, 0, 0, 1}));
}

TEST(ReferenceDegenerate, LightAtAVertexWhoseNormalIsZero) {
    // Scale (0, 1, 1) maps (5, 0, 0) onto the light at the origin, and the normal +z onto zero:
    // L = N = 0, so a 90-degree spot with exponent 0 sees -L.S = 0 = cos 90 (inside, 0^0 = 1)
    // and the point gets emission plus the light's ambient, 0.5 * 0.2.
    scene_parts parts;
    parts.transform = R"([{"scale": [0, 1, 1]}])";
    parts.lights = R"([{"position": [0, 0, 0, 1], "ambient": [0.5, 0.5, 0.5],
                        "spot": {"direction": [0, 0, -1], "cutoff": 90}}])";
    parts.material = R"({"ambient": [0.2, 0.2, 0.2], "diffuse": [1, 1, 1], "specular": [1, 1, 1],
                         "emission": [0, 0, 0.25], "shininess": 5})";
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), {5, 0, 0}, {0, 0, 1}, false),
                            {0.1, 0.1, 0.35, 1}));
}

TEST(ReferenceDegenerate, LPlusVZeroHasNoSpecular) {
    // Orthographic (V = +z), light from -z (L = -z), N = -z: N.L = 1 > 0 but L + V = 0 and H is
    // undefined: the specular term is 0 even with shininess 0 (which would otherwise give 1).
    scene_parts parts;
    parts.camera = R"({"eye": [0, 0, 3], "projection": "orthographic"})";
    parts.lights = R"([{"position": [0, 0, -1, 0]}])";
    parts.material = R"({"ambient": [0, 0, 0], "diffuse": [0, 0, 0], "specular": [1, 1, 1],
                         "shininess": 0})";
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), origin, minus_z), grey(0)));
    // Perspective, the vertex on the axis: V = normalize(-P) = +z, the same.
    parts.camera = R"({"eye": [0, 0, 3]})";
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), origin, minus_z), grey(0)));
    // Phong has no H: R = 2 (N.L) N - L = -z, R.V = -1, max(R.V, 0)^0 = 0^0 = 1.
    parts.model = "phong";
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), origin, minus_z), grey(1)));
}

TEST(ReferenceDegenerate, VertexAtTheEye) {
    // Perspective with P = 0: V = +z. Light from +z, N = +z: H = N, spec = 1.
    scene_parts parts;
    parts.lights = R"([{"position": [0, 0, 1, 0]}])";
    parts.material = R"({"ambient": [0, 0, 0], "diffuse": [0, 0, 0], "specular": [1, 1, 1],
                         "shininess": 5})";
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), {0, 0, 3}, plus_z), grey(1)));
}

TEST(ReferenceDegenerate, ShadeEyeWithAZeroOrNonFiniteNormal) {
    // reference_shade_eye with N = 0, or N with an infinity or a NaN: emission and ambient only.
    scene_parts parts;
    parts.ambient = "[1, 1, 1]";
    parts.lights = R"([{"position": [0, 0, 1, 0], "ambient": [0.5, 0.5, 0.5]}])";
    parts.material = R"({"ambient": [0.2, 0.2, 0.2], "diffuse": [1, 1, 1], "specular": [1, 1, 1],
                         "emission": [0.1, 0.1, 0.1]})";
    const auto scene = make_scene(parts);
    const auto& surface = scene.objects[0].surface;
    const glm::dvec3 P{0, 0, -3};
    const double inf = std::numeric_limits<double>::infinity();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (const glm::dvec3 N : {glm::dvec3(0), glm::dvec3(inf, 0, 0), glm::dvec3(0, nan, 1)}) {
        EXPECT_TRUE(colour_near(reference_shade_eye(scene, surface, P, N), grey(0.1 + 0.2 + 0.1)));
    }
    // A tiny but non-zero N is a direction like any other: + diffuse 1 + specular 1 (shininess 0).
    EXPECT_TRUE(colour_near(reference_shade_eye(scene, surface, P, {0, 0, 1e-300}, false),
                            grey(0.1 + 0.2 + 0.1 + 1 + 1)));
}

TEST(ReferenceDegenerate, BrightColoursClampOnlyWhenAsked) {
    // I_d = 10 on k_d = (1, 0.05, -1) with N.L = 1: (10, 0.5, -10); alpha is k_d's 0.5.
    scene_parts parts;
    parts.lights = R"([{"position": [0, 0, 1, 0], "diffuse": [10, 10, 10]}])";
    parts.material =
        R"({"ambient": [0, 0, 0], "diffuse": [1, 0.05, -1, 0.5], "specular": [0, 0, 0]})";
    const auto scene = make_scene(parts);
    EXPECT_TRUE(colour_near(colour_at(scene, origin, plus_z, false), {10, 0.5, -10, 0.5}));
    EXPECT_TRUE(colour_near(colour_at(scene, origin, plus_z), {1, 0.5, 0, 0.5}));
    // Specular far above 1 as well: I_s = 1000, k_s = 1, N = H = +z with the light on the axis.
    parts.lights =
        R"([{"position": [0, 0, 1, 0], "diffuse": [0, 0, 0], "specular": [1000, 1000, 1000]}])";
    parts.material = R"({"ambient": [0, 0, 0], "specular": [1, 1, 1], "shininess": 100})";
    EXPECT_TRUE(
        colour_near(colour_at(make_scene(parts), origin, plus_z, false), {1000, 1000, 1000, 1}));
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), origin, plus_z), {1, 1, 1, 1}));
}

TEST(ReferenceQuantize, Section8Rounding) {
    EXPECT_EQ(reference_channel(0.5), 128); // 127.5 rounds up
    EXPECT_EQ(reference_channel(-1), 0);
    EXPECT_EQ(reference_channel(2), 255);
    EXPECT_EQ(reference_channel(0), 0);
    EXPECT_EQ(reference_channel(1), 255);
    EXPECT_EQ(reference_channel(1.0 / 255), 1);
    EXPECT_EQ(reference_channel(0.4 / 255), 0);
    EXPECT_EQ(reference_channel(0.6 / 255), 1);
    EXPECT_EQ(reference_channel(254.6 / 255), 255);
    EXPECT_EQ(reference_channel(std::numeric_limits<double>::quiet_NaN()), 0);
    EXPECT_EQ(reference_channel(std::numeric_limits<double>::infinity()), 255);
}

} // namespace
} // namespace halfway::test
