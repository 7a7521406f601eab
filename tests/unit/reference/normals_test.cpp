// The normal matrix by hand: non-uniform scale, mirroring, singular transforms and extreme
// magnitudes. The camera is at (0, 0, 3) (eye directions are world directions) and the material
// is diffuse-only white, so with a directional light along an axis the colour is that component
// of the transformed unit normal (clamped at 0).

#include "reference_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace halfway::test {
namespace {

const glm::dvec3 plus_x{1, 0, 0};
const glm::dvec3 plus_y{0, 1, 0};

protocol::scene transformed(const std::string& transform, const std::string& lights) {
    scene_parts parts;
    parts.transform = transform;
    parts.lights = lights;
    return make_scene(parts);
}

// The unit-sphere point at theta = 60, phi = 30 degrees: (sin t cos f, cos t, -sin t sin f).
const glm::dvec3 sphere_point{0.75, 0.5, -std::sqrt(3.0) / 4};

TEST(ReferenceNormals, NonUniformScaleGivesTheEllipsoidNormal) {
    // Scale (2, 1, 1) maps the unit sphere onto x^2 / 4 + y^2 + z^2 = 1, whose gradient at the
    // image (2 px, py, pz) is proportional to (px / 2, py, pz).
    const glm::dvec3 analytic = glm::normalize(
        glm::dvec3(sphere_point.x / 2, sphere_point.y, sphere_point.z)); // (0.375, 0.5, -0.433)
    const auto from_x = transformed(R"([{"scale": [2, 1, 1]}])", R"([{"position": [1, 0, 0, 0]}])");
    const auto from_y = transformed(R"([{"scale": [2, 1, 1]}])", R"([{"position": [0, 1, 0, 0]}])");
    EXPECT_TRUE(colour_near(colour_at(from_x, sphere_point, sphere_point), grey(analytic.x)));
    EXPECT_TRUE(colour_near(colour_at(from_y, sphere_point, sphere_point), grey(analytic.y)));
    // The light along the analytic normal itself gives N.L = 1.
    const std::string along = R"([{"position": [0.375, 0.5, -0.4330127018922193, 0]}])";
    EXPECT_TRUE(colour_near(
        colour_at(transformed(R"([{"scale": [2, 1, 1]}])", along), sphere_point, sphere_point),
        grey(1)));
    // The matrix itself: proportional to diag(1/2, 1, 1).
    const glm::dmat3 m =
        reference_normal_matrix(glm::dmat3(glm::dvec3(2, 0, 0), {0, 1, 0}, {0, 0, 1}));
    const glm::dvec3 n = glm::normalize(m * sphere_point);
    EXPECT_LT(glm::length(n - analytic), 1e-15);
}

TEST(ReferenceNormals, RotationAfterScale) {
    // rotate 90 about z, then scale (2, 1, 1) (model = R S): the ellipsoid normal, rotated by
    // (x, y, z) -> (-y, x, z). Light from +y reads the rotated y, which is the unrotated x.
    const glm::dvec3 analytic =
        glm::normalize(glm::dvec3(sphere_point.x / 2, sphere_point.y, sphere_point.z));
    const auto scene = transformed(R"([{"rotate": {"angle": 90, "axis": [0, 0, 1]}},
                                       {"scale": [2, 1, 1]}])",
                                   R"([{"position": [0, 1, 0, 0]}])");
    EXPECT_TRUE(colour_near(colour_at(scene, sphere_point, sphere_point), grey(analytic.x)));
    const auto from_minus_x =
        transformed(R"([{"rotate": {"angle": 90, "axis": [0, 0, 1]}}, {"scale": [2, 1, 1]}])",
                    R"([{"position": [-1, 0, 0, 0]}])");
    EXPECT_TRUE(colour_near(colour_at(from_minus_x, sphere_point, sphere_point), grey(analytic.y)));
}

TEST(ReferenceNormals, MirrorKeepsNormalsOutward) {
    // Scale (-1, 1, 1): the sphere point (1, 0, 0) goes to (-1, 0, 0), where the outward normal
    // is -x. The inverse transpose diag(-1, 1, 1) gives -x; the cofactor matrix diag(1, -1, -1)
    // (det = -1) would give +x, pointing inward.
    const std::string mirror = R"([{"scale": [-1, 1, 1]}])";
    EXPECT_TRUE(colour_near(
        colour_at(transformed(mirror, R"([{"position": [-1, 0, 0, 0]}])"), plus_x, plus_x),
        grey(1)));
    EXPECT_TRUE(colour_near(
        colour_at(transformed(mirror, R"([{"position": [1, 0, 0, 0]}])"), plus_x, plus_x),
        grey(0)));
    // (0, 1, 0) stays put with normal +y; the cofactor would turn it to -y.
    EXPECT_TRUE(colour_near(
        colour_at(transformed(mirror, R"([{"position": [0, 1, 0, 0]}])"), plus_y, plus_y),
        grey(1)));
    // A mirror in all three axes (det = -1) too: (1, 0, 0) -> (-1, 0, 0), normal -x.
    EXPECT_TRUE(colour_near(
        colour_at(transformed(R"([{"scale": [-1, -1, -1]}])", R"([{"position": [-1, 0, 0, 0]}])"),
                  plus_x, plus_x),
        grey(1)));
}

TEST(ReferenceNormals, SingularScaleUsesTheCofactor) {
    // Scale (0, 1, 1) flattens the sphere onto the plane x = 0. Its cofactor is diag(1, 0, 0):
    // the normal +x stays +x (lit head on by a light from +x), +y becomes zero.
    const auto scene = transformed(R"([{"scale": [0, 1, 1]}])", R"([{"position": [1, 0, 0, 0]}])");
    EXPECT_TRUE(colour_near(colour_at(scene, plus_x, plus_x), grey(1)));
    const glm::dmat3 m =
        reference_normal_matrix(glm::dmat3(glm::dvec3(0, 0, 0), {0, 1, 0}, {0, 0, 1}));
    EXPECT_EQ(m * plus_x, glm::dvec3(1, 0, 0));
    EXPECT_EQ(m * plus_y, glm::dvec3(0, 0, 0));
    // Rotated first (model = R_y(30) S): the cofactor column for +x is R e_y x R e_z = R e_x =
    // (cos 30, 0, -sin 30); a light from there gives N.L = 1.
    const auto rotated =
        transformed(R"([{"rotate": {"angle": 30, "axis": [0, 1, 0]}}, {"scale": [0, 1, 1]}])",
                    R"([{"position": [0.8660254037844387, 0, -0.5, 0]}])");
    EXPECT_TRUE(colour_near(colour_at(rotated, plus_x, plus_x), grey(1)));
    // A point of the sphere off the axes: its normal keeps only the x part, finite.
    const glm::dvec4 c = colour_at(rotated, sphere_point, sphere_point);
    EXPECT_TRUE(colour_near(c, grey(1))); // (0.75, 0, 0) normalizes to +x
}

TEST(ReferenceNormals, ZeroNormalGetsOnlyEmissionAndAmbient) {
    // Scale (0, 1, 1) turns the normal +y into zero. Emission (0.1, 0, 0), global ambient 0.5
    // times k_a 0.2, the light's ambient 0.3 times k_a 0.2; no diffuse, no specular although the
    // light shines straight along the lost normal.
    scene_parts parts;
    parts.transform = R"([{"scale": [0, 1, 1]}])";
    parts.ambient = "[0.5, 0.5, 0.5]";
    parts.lights = R"([{"position": [0, 1, 0, 0], "ambient": [0.3, 0.3, 0.3]}])";
    parts.material = R"({"ambient": [0.2, 0.2, 0.2], "diffuse": [1, 1, 1], "specular": [1, 1, 1],
                         "emission": [0.1, 0, 0], "shininess": 10})";
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), plus_y, plus_y),
                            {0.1 + 0.1 + 0.06, 0.1 + 0.06, 0.1 + 0.06, 1}));
    // A spot light's ambient term keeps its att * spot: light at (0, 0, 2), attenuation kq = 1,
    // spot down -z, cutoff 90, exponent 1. The vertex (0, 1, 0) stays at (0, 1, 0): d = sqrt(5),
    // att = 1/5, L = (0, -1, 2) / sqrt(5), spot = -L.S = 2 / sqrt(5).
    parts.ambient = "[0, 0, 0]";
    parts.lights =
        R"([{"position": [0, 0, 2, 1], "ambient": [0.3, 0.3, 0.3], "attenuation": [0, 0, 1],
                        "spot": {"direction": [0, 0, -1], "cutoff": 90, "exponent": 1}}])";
    const double ambient = 0.2 * (2 / std::sqrt(5.0)) * 0.3 * 0.2;
    EXPECT_TRUE(colour_near(colour_at(make_scene(parts), plus_y, plus_y),
                            {0.1 + ambient, ambient, ambient, 1}));
    // Scale 0 on every axis: every normal is zero, everything is finite.
    parts.transform = R"([{"scale": [0, 0, 0]}])";
    const glm::dvec4 flat = colour_at(make_scene(parts), plus_y, plus_y, false);
    EXPECT_TRUE(all_finite(flat));
    EXPECT_EQ(reference_normal_matrix(glm::dmat3(0.0)), glm::dmat3(0.0));
}

TEST(ReferenceNormals, SingularThresholdIsRelativeToTheColumnNorms) {
    // The 3x3 with columns (1, 0, 0), (1, e, 0), (0, 0, 1): det = e, column norms about 1, so
    // |det| / (|c0| |c1| |c2|) is about |e|. Its inverse transpose has rows (1, 0, 0),
    // (-1/e, 1/e, 0), (0, 0, 1) and maps +x to (1, -1/e, 0); the cofactor (e times that) maps
    // +x to (e, -1, 0). Same direction for e > 0; for e < 0 the y components differ in sign.
    // |e| = 1e-11 is above the 1e-12 threshold (inverse transpose), 1e-13 below (cofactor).
    auto y_of_normal = [](double e, double scale) {
        const glm::dmat3 m =
            reference_normal_matrix(scale * glm::dmat3(glm::dvec3(1, 0, 0), {1, e, 0}, {0, 0, 1}));
        return glm::normalize(m * glm::dvec3(1, 0, 0)).y;
    };
    for (const double scale : {1.0, 1e100, 1e-100}) { // the overall scale does not matter
        EXPECT_NEAR(y_of_normal(1e-11, scale), -1, 1e-15) << scale;
        EXPECT_NEAR(y_of_normal(-1e-11, scale), 1, 1e-15) << scale; // invertible
        EXPECT_NEAR(y_of_normal(1e-13, scale), -1, 1e-15) << scale;
        EXPECT_NEAR(y_of_normal(-1e-13, scale), -1, 1e-15) << scale; // singular: the cofactor
    }
    // A short column alone is not singular: diag(-1e-13, 1, 1) has orthogonal columns (ratio 1),
    // an exactly known negative determinant, and mirrors +x like any mirror.
    const glm::dmat3 thin =
        reference_normal_matrix(glm::dmat3(glm::dvec3(-1e-13, 0, 0), {0, 1, 0}, {0, 0, 1}));
    EXPECT_NEAR(glm::normalize(thin * glm::dvec3(1, 0, 0)).x, -1, 1e-15);
}

TEST(ReferenceNormals, ExtremeMagnitudesStayFinite) {
    // A uniform scale of 1e200 (its determinant, 1e600, would overflow) or 1e-200 leaves the
    // normal as it is; a directional light along it gives N.L = 1.
    for (const char* scale : {"1e200", "1e-200"}) {
        const std::string transform =
            std::string(R"([{"scale": [)") + scale + ", " + scale + ", " + scale + "]}]";
        const auto scene = transformed(transform, R"([{"position": [1, 0, 0, 0]}])");
        EXPECT_TRUE(colour_near(colour_at(scene, plus_x, plus_x), grey(1))) << scale;
    }
}

TEST(ReferenceNormals, LargeCoordinatesCostNoPrecision) {
    // docs/protocol.md section 4: the scene moved as a whole by 1e7 (object, light and camera)
    // shades the same. A point light at (1, 2, 3) near a sphere point, specular on.
    const double s14 = std::sqrt(14.0);
    const glm::dvec3 p{1 / s14, 2 / s14, 3 / s14};
    auto shade = [&](const std::string& offset, const std::string& light, const std::string& eye) {
        scene_parts parts;
        parts.camera = R"({"eye": )" + eye + R"(, "at": )" + offset + "}";
        parts.transform = R"([{"translate": )" + offset + "}]";
        parts.lights = R"([{"position": )" + light + "}]";
        parts.material = R"({"diffuse": [1, 1, 1], "specular": [1, 1, 1], "shininess": 20})";
        return colour_at(make_scene(parts), p, p, false);
    };
    const glm::dvec4 near_origin = shade("[0, 0, 0]", "[1, 2, 3, 1]", "[0, 0, 3]");
    const glm::dvec4 far_away =
        shade("[1e7, 1e7, 1e7]", "[10000001, 10000002, 10000003, 1]", "[1e7, 1e7, 10000003]");
    EXPECT_TRUE(colour_near(far_away, near_origin, 1e-8));
}

} // namespace
} // namespace halfway::test
