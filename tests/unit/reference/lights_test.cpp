// Lights by hand: directional, point, attenuation, spot cones, frames, projections, the two
// lighting models and shininess 0. Unless a test says otherwise the camera is at (0, 0, 3)
// looking at the origin (the view is a translation by -3 in z, so eye-space directions are
// world directions), the material is diffuse-only white (k_a = 0, k_d = 1, k_s = 0), the light
// is white (I_d = I_s = 1, I_a = 0) and so a colour reads as att * spot * max(N.L, 0).

#include "reference_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace halfway::test {
namespace {

const glm::dvec3 origin{0, 0, 0};
const glm::dvec3 plus_x{1, 0, 0};
const glm::dvec3 plus_y{0, 1, 0};
const glm::dvec3 plus_z{0, 0, 1};

protocol::scene with_lights(const std::string& lights) {
    scene_parts parts;
    parts.lights = lights;
    return make_scene(parts);
}

TEST(ReferenceLights, DirectionalVersusPoint) {
    // The same (1, 0, 1) as a direction and as a point, seen from (1, 0, 0) with normal +z:
    // directional L = (1, 0, 1) / sqrt(2), N.L = 1 / sqrt(2); the point light is straight
    // above, L = +z, N.L = 1. From the origin both are the direction (1, 0, 1) / sqrt(2).
    const auto directional = with_lights(R"([{"position": [1, 0, 1, 0]}])");
    const auto point = with_lights(R"([{"position": [1, 0, 1, 1]}])");
    EXPECT_TRUE(colour_near(colour_at(directional, plus_x, plus_z), grey(1 / std::sqrt(2.0))));
    EXPECT_TRUE(colour_near(colour_at(point, plus_x, plus_z), grey(1)));
    EXPECT_TRUE(colour_near(colour_at(directional, origin, plus_z), grey(1 / std::sqrt(2.0))));
    EXPECT_TRUE(colour_near(colour_at(point, origin, plus_z), grey(1 / std::sqrt(2.0))));
}

TEST(ReferenceLights, NegativeWIsTheSamePoint) {
    // (0, 0, -2, -1) is the point (0, 0, 2).
    const auto negative = with_lights(R"([{"position": [0, 0, -2, -1]}])");
    const auto positive = with_lights(R"([{"position": [0, 0, 2, 1]}])");
    const glm::dvec3 n = glm::normalize(glm::dvec3(1, 0, 1));
    EXPECT_TRUE(colour_near(colour_at(negative, plus_x, n), colour_at(positive, plus_x, n)));
    EXPECT_TRUE(colour_near(colour_at(negative, origin, plus_z), grey(1)));
}

TEST(ReferenceLights, Attenuation) {
    // Light 2 above the origin: d = 2. 1 / (kc + kl d + kq d^2).
    EXPECT_TRUE(colour_near(
        colour_at(with_lights(R"([{"position": [0, 0, 2, 1], "attenuation": [0, 0, 1]}])"), origin,
                  plus_z),
        grey(0.25)));
    EXPECT_TRUE(colour_near(
        colour_at(with_lights(R"([{"position": [0, 0, 2, 1], "attenuation": [0, 1, 0]}])"), origin,
                  plus_z),
        grey(0.5)));
    EXPECT_TRUE(colour_near(
        colour_at(with_lights(R"([{"position": [0, 0, 2, 1], "attenuation": [1, 1, 1]}])"), origin,
                  plus_z),
        grey(1.0 / 7)));
    // Attenuation scales the light's ambient term too: I_a = 1, k_a = 1, N.L = 0 -> 1/4.
    scene_parts parts;
    parts.lights =
        R"([{"position": [0, 0, 2, 1], "attenuation": [0, 0, 1], "ambient": [1, 1, 1]}])";
    parts.material = R"({"ambient": [1, 1, 1], "diffuse": [0, 0, 0], "specular": [0, 0, 0]})";
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), origin, plus_x), grey(0.25)));
}

TEST(ReferenceLights, DirectionalLightsAreNotAttenuated) {
    const auto scene = with_lights(R"([{"position": [0, 0, 2, 0], "attenuation": [0, 0, 1]}])");
    EXPECT_TRUE(colour_near(colour_at(scene, origin, plus_z), grey(1)));
}

TEST(ReferenceLights, SpotInsideAndOutsideTheCone) {
    // Spot at (0, 0, 2) pointing down (-z), cutoff 30 (cos = 0.866), exponent 2.
    const auto scene = with_lights(
        R"([{"position": [0, 0, 2, 1], "spot": {"direction": [0, 0, -1], "cutoff": 30, "exponent": 2}}])");
    // On the axis: -L.S = 1, spot = 1, N.L = 1.
    EXPECT_TRUE(colour_near(colour_at(scene, origin, plus_z), grey(1)));
    // At (1, 0, 0): L = (-1, 0, 2) / sqrt(5), -L.S = 2 / sqrt(5) = 0.894 >= 0.866: inside,
    // spot = (2 / sqrt(5))^2 = 0.8; N.L = 2 / sqrt(5).
    EXPECT_TRUE(colour_near(colour_at(scene, plus_x, plus_z), grey(0.8 * 2 / std::sqrt(5.0))));
    // At (2, 0, 0): -L.S = 2 / sqrt(8) = 0.707 < 0.866: outside, 0.
    EXPECT_TRUE(colour_near(colour_at(scene, 2.0 * plus_x, plus_z), grey(0)));
}

TEST(ReferenceLights, SpotExactlyAtTheCutoffEdge) {
    // Light at (0, 1, 0), spot direction -z, the vertex at the origin: L = +y is perpendicular
    // to S, -L.S = 0 exactly, which is cos(90): on the edge of a 90-degree cone, so inside.
    // With exponent 0 the spot factor is 0^0 = 1; with exponent 1 it is 0. The light's ambient
    // (0.25, k_a = 1) shows the factor as well: colour = spot * (0.25 + N.L), N = +y.
    auto edge = [](const char* cutoff, const char* exponent) {
        scene_parts parts;
        parts.lights =
            std::string(R"([{"position": [0, 1, 0, 1], "ambient": [0.25, 0.25, 0.25],)") +
            R"( "spot": {"direction": [0, 0, -1], "cutoff": )" + cutoff + R"(, "exponent": )" +
            exponent + "}}]";
        parts.material = R"({"ambient": [1, 1, 1], "diffuse": [1, 1, 1], "specular": [0, 0, 0]})";
        return colour_at(make_scene(parts), origin, plus_y, false);
    };
    EXPECT_TRUE(colour_near(edge("90", "0"), grey(1.25)));
    EXPECT_TRUE(colour_near(edge("90", "1"), grey(0)));
    EXPECT_TRUE(colour_near(edge("89.999", "0"), grey(0))); // just outside
    // Cutoff 0: only the exact axis is inside (-L.S = 1 = cos 0).
    const auto narrow = with_lights(
        R"([{"position": [0, 0, 2, 1], "spot": {"direction": [0, 0, -1], "cutoff": 0, "exponent": 5}}])");
    EXPECT_TRUE(colour_near(colour_at(narrow, origin, plus_z), grey(1)));
    EXPECT_TRUE(colour_near(colour_at(narrow, 1e-3 * plus_x, plus_z), grey(0)));
}

TEST(ReferenceLights, SpotCutoff180IsNoSpot) {
    // Cutoff 180 is no cone (the exponent is ignored): a plain point light.
    const auto scene = with_lights(
        R"([{"position": [0, 0, 2, 1], "spot": {"direction": [0, 0, 1], "cutoff": 180, "exponent": 50}}])");
    EXPECT_FALSE(reference_lights(scene)[0].spot_direction);
    EXPECT_TRUE(colour_near(colour_at(scene, origin, plus_z), grey(1)));
    // A hand-built light whose spot says 180 is no spot either.
    protocol::scene built = scene;
    built.lights[0].spot = protocol::spotlight{{0, 0, 1}, 180, 50};
    EXPECT_FALSE(reference_lights(built)[0].spot_direction);
    EXPECT_TRUE(colour_near(colour_at(built, origin, plus_z), grey(1)));
}

TEST(ReferenceLights, WorldLightsGoThroughTheViewMatrix) {
    // Camera at (3, 0, 0) looking at the origin, up +y: eye x = world -z, eye y = world y,
    // eye z = world +x, and the origin is at eye (0, 0, -3).
    scene_parts parts;
    parts.camera = R"({"eye": [3, 0, 0]})";
    parts.lights = R"([{"position": [0, 0, 1, 0]}, {"position": [0, 0, 0, 1]},
                       {"position": [0, 0, 1, 0], "frame": "eye"},
                       {"position": [0, 2, 0, 1], "spot": {"direction": [0, 0, -1], "cutoff": 45}}])";
    const auto lights = reference_lights(make_scene(parts));
    ASSERT_EQ(lights.size(), 4u);
    EXPECT_TRUE(colour_near(lights[0].position, {-1, 0, 0, 0}));
    EXPECT_TRUE(lights[0].directional);
    EXPECT_TRUE(colour_near(lights[1].position, {0, 0, -3, 1}));
    EXPECT_TRUE(colour_near(lights[2].position, {0, 0, 1, 0})); // eye frame: as given
    EXPECT_TRUE(colour_near(lights[3].position, {0, 2, -3, 1}));
    ASSERT_TRUE(lights[3].spot_direction);
    EXPECT_LT(glm::length(*lights[3].spot_direction - glm::dvec3(1, 0, 0)), 1e-15);
    EXPECT_NEAR(lights[3].spot_cos_cutoff, std::sqrt(0.5), 1e-15);
}

TEST(ReferenceLights, HeadlightFollowsTheCamera) {
    // Camera at (3, 0, 0). An eye-frame point light at the eye origin is at the camera: it
    // lights the origin's +x-facing normal head on and a +z-facing normal edge on. A world-frame
    // light at (0, 0, 3) does the opposite.
    scene_parts parts;
    parts.camera = R"({"eye": [3, 0, 0]})";
    parts.lights = R"([{"position": [0, 0, 0, 1], "frame": "eye"}])";
    const auto headlight = make_scene(parts);
    parts.lights = R"([{"position": [0, 0, 3, 1]}])";
    const auto fixed = make_scene(parts);
    EXPECT_TRUE(colour_near(colour_at(headlight, origin, plus_x), grey(1)));
    EXPECT_TRUE(colour_near(colour_at(headlight, origin, plus_z), grey(0)));
    EXPECT_TRUE(colour_near(colour_at(fixed, origin, plus_x), grey(0)));
    EXPECT_TRUE(colour_near(colour_at(fixed, origin, plus_z), grey(1)));
    // An eye-frame spot direction is in eye coordinates too: eye -z is world -x, pointing from
    // the camera at the origin, so the origin is on the axis of a narrow cone.
    parts.lights = R"([{"position": [0, 0, 0, 1], "frame": "eye",
                        "spot": {"direction": [0, 0, -1], "cutoff": 1}}])";
    const auto spot = make_scene(parts);
    EXPECT_TRUE(colour_near(colour_at(spot, origin, plus_x), grey(1)));
    EXPECT_TRUE(colour_near(colour_at(spot, plus_z, plus_x), grey(0))); // 18 degrees off axis
}

// Specular-only white material with the given shininess.
std::string specular_material(const char* shininess) {
    return std::string(R"({"ambient": [0, 0, 0], "diffuse": [0, 0, 0], "specular": [1, 1, 1],)") +
           R"( "shininess": )" + shininess + "}";
}

TEST(ReferenceLights, OrthographicViewVectorIsPlusZ) {
    // Vertex (1, 0, 0) with normal +z, directional light +z, specular only, shininess 1.
    scene_parts parts;
    parts.lights = R"([{"position": [0, 0, 1, 0]}])";
    parts.material = specular_material("1");
    parts.camera = R"({"eye": [0, 0, 3], "projection": "orthographic"})";
    // Orthographic: V = +z = L = N, so H = N and spec = 1.
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), plus_x, plus_z), grey(1)));
    // Perspective: P = (1, 0, -3), V = (-1, 0, 3) / sqrt(10), cos(angle L, V) = 3 / sqrt(10),
    // N.H = cos(angle / 2) = sqrt((1 + 3 / sqrt(10)) / 2), about 0.98709.
    parts.camera = R"({"eye": [0, 0, 3]})";
    const double n_dot_h = std::sqrt((1 + 3 / std::sqrt(10.0)) / 2);
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), plus_x, plus_z), grey(n_dot_h)));
    // On the axis both agree.
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), origin, plus_z), grey(1)));
}

TEST(ReferenceLights, PhongVersusBlinnPhong) {
    // Orthographic (V = +z), N = +z, L 60 degrees from N: L = (sqrt(3) / 2, 0, 1 / 2).
    // Blinn-Phong: H is 30 degrees from N, N.H = sqrt(3) / 2; shininess 2 -> 3/4.
    // Phong: R = 2 (N.L) N - L = (-sqrt(3) / 2, 0, 1 / 2), R.V = 1 / 2; shininess 2 -> 1/4.
    scene_parts parts;
    parts.camera = R"({"eye": [0, 0, 3], "projection": "orthographic"})";
    parts.lights = R"([{"position": [1.7320508075688772, 0, 1, 0]}])";
    parts.material = specular_material("2");
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), origin, plus_z), grey(0.75)));
    parts.model = "phong";
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), origin, plus_z), grey(0.25)));
}

TEST(ReferenceLights, ShininessZeroWhereNDotHIsZero) {
    // Orthographic (V = +z), light from +x: H = (1, 0, 1) / sqrt(2). N = (1, 0, -1) / sqrt(2)
    // has N.L = 1 / sqrt(2) > 0 and N.H = 0: with shininess 0 the specular factor is 0^0 = 1.
    scene_parts parts;
    parts.camera = R"({"eye": [0, 0, 3], "projection": "orthographic"})";
    parts.lights = R"([{"position": [1, 0, 0, 0]}])";
    parts.material = specular_material("0");
    const glm::dvec3 n{1, 0, -1};
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), origin, n), grey(1)));
    // N.L <= 0: no specular, whatever the shininess.
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), origin, {-1, 0, -1}), grey(0)));
    // Shininess 1 at the same point: 0^1 = 0.
    parts.material = specular_material("1");
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), origin, n), grey(0)));
}

TEST(ReferenceLights, EmissionAndGlobalAmbient) {
    // No lights: emission + global ambient * k_a; alpha is the diffuse alpha.
    scene_parts parts;
    parts.ambient = "[0.5, 0.25, 1]";
    parts.material = R"({"ambient": [0.2, 0.4, 0.6], "diffuse": [1, 1, 1, 0.5],
                         "emission": [0.1, 0, 0.05]})";
    EXPECT_TRUE(
        colour_near(colour_at(make_scene(parts), origin, plus_z), {0.2, 0.1, 0.65, 0.5}, 1e-15));
}

TEST(ReferenceLights, LightsAddUp) {
    // Two directional lights from +x and +z on the normal (1, 0, 1) / sqrt(2): 2 / sqrt(2).
    const auto scene = with_lights(R"([{"position": [1, 0, 0, 0]}, {"position": [0, 0, 1, 0]}])");
    EXPECT_TRUE(colour_near(colour_at(scene, origin, {1, 0, 1}, false), grey(std::sqrt(2.0))));
    EXPECT_TRUE(colour_near(colour_at(scene, origin, {1, 0, 1}), grey(1)));
}

} // namespace
} // namespace halfway::test
