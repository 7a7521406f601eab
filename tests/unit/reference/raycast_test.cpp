// The ray caster and the error metrics are the ground truth of every accuracy number, so they
// are checked by hand here: hits and normals against closed forms, coverage against areas,
// metrics against images whose error is known exactly.

#include "image_error.hpp"
#include "reference_lighting.hpp"
#include "reference_raycast.hpp"

#include <halfway/protocol/parse.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace halfway::test {
namespace {

protocol::scene parse(const std::string& text) {
    auto result = protocol::parse_scene(text);
    EXPECT_TRUE(result.value) << text;
    return result.value ? *result.value : protocol::scene{};
}

raycast_image cast(const protocol::scene& scene) {
    auto result = reference_raycast(scene);
    EXPECT_TRUE(std::holds_alternative<raycast_image>(result));
    return std::get<raycast_image>(std::move(result));
}

TEST(RayCast, PixelRaysGoThroughPixelCentres) {
    const auto ortho = parse(R"({"image": {"width": 4, "height": 2},
        "camera": {"projection": "orthographic"}, "objects": []})");
    const auto ray = reference_pixel_ray(ortho, 0, 0);
    // left = -aspect = -2, top = 1: the first centre is a quarter pixel in.
    EXPECT_DOUBLE_EQ(ray.origin.x, -2 + 0.5);
    EXPECT_DOUBLE_EQ(ray.origin.y, 1 - 0.5);
    EXPECT_EQ(ray.direction, glm::dvec3(0, 0, -1));
    const auto perspective = parse(R"({"image": {"width": 3, "height": 3}, "objects": []})");
    const auto centre = reference_pixel_ray(perspective, 1, 1);
    EXPECT_NEAR(glm::length(centre.direction - glm::dvec3(0, 0, -1)), 0, 1e-15);
    // The top-left centre is 2/3 of the half field of view up and left.
    const auto corner = reference_pixel_ray(perspective, 0, 0);
    const double t = std::tan(45.0 / 2 * std::numbers::pi / 180) * 2 / 3;
    EXPECT_NEAR(corner.direction.y / -corner.direction.z, t, 1e-15);
    EXPECT_NEAR(corner.direction.x / -corner.direction.z, -t, 1e-15);
}

TEST(RayCast, TheCentreOfTheDefaultSceneIsTheSpheresNearestPoint) {
    auto scene = parse(std::string(protocol::default_scene_json()));
    scene.image.width = scene.image.height = 1;
    const auto image = cast(scene);
    ASSERT_TRUE(image.covered[0]);
    const glm::dvec4 expected =
        reference_vertex_colour(scene, scene.objects[0], {0, 0, 1}, {0, 0, 1});
    for (int c = 0; c < 4; ++c) {
        EXPECT_NEAR(image.colour[0][c], expected[c], 1e-12);
    }
}

TEST(RayCast, CoverageOfASphereIsItsDiscArea) {
    // Orthographic, radius 0.5 of a [-1, 1] view over 400 pixels: a disc of 100 pixels radius.
    const auto image = cast(parse(R"({"image": {"width": 400, "height": 400},
        "camera": {"projection": "orthographic"},
        "objects": [{"mesh": {"sphere": {"radius": 0.5}}}]})"));
    std::size_t covered = 0;
    for (const auto c : image.covered) {
        covered += c;
    }
    EXPECT_NEAR(double(covered), std::numbers::pi * 100 * 100, 0.002 * std::numbers::pi * 1e4);
}

TEST(RayCast, TransformedSurfacesAndTheirNormals) {
    // An emissive-free white surface under a headlight along the view axis (eye frame): with
    // orthographic V = L = +z the colour is N.z of the unit normal, so the image reads the
    // normal back.
    const std::string light =
        R"("lights": [{"position": [0, 0, 1, 0], "frame": "eye", "specular": [0, 0, 0]}],)";
    const std::string material = R"("material": {"diffuse": [1, 1, 1], "ambient": [0, 0, 0]})";
    // A sphere stretched 2x along x: at (x, 0) on the silhouette's axis, the ellipse normal.
    auto stretched = cast(parse(R"({"image": {"width": 400, "height": 200},
        "camera": {"projection": "orthographic", "left": -2, "right": 2, "bottom": -1, "top": 1},
        )" + light + R"( "objects": [{"mesh": {"sphere": {}}, )" +
                                material + R"(, "transform": [{"scale": [2, 1, 1]}]}]})"));
    const std::uint32_t column = 300; // x = -2 + 4 * 300.5 / 400 = 1.005
    const double x = -2 + 4 * (column + 0.5) / 400;
    const double z = std::sqrt(1 - x * x / 4);
    const glm::dvec3 normal = glm::normalize(glm::dvec3(x / 4, 0, z));
    // Row 99 and 100 straddle y = 0 by half a pixel: y = 0.005.
    const double y = 1 - 2 * (99 + 0.5) / 200;
    const double zy = std::sqrt(1 - x * x / 4 - y * y);
    const glm::dvec3 exact = glm::normalize(glm::dvec3(x / 4, y, zy));
    EXPECT_NEAR(stretched.colour[stretched.index(column, 99)].r, exact.z, 1e-12);
    EXPECT_NEAR(exact.z, normal.z, 1e-4); // and near the y = 0 value

    // A box turned 30 degrees about y: its +z face's normal has z = cos 30.
    auto box = cast(parse(R"({"image": {"width": 64, "height": 64},
        "camera": {"projection": "orthographic"}, )" +
                          light + R"( "objects": [{"mesh": {"box": {}}, )" + material +
                          R"(, "transform": [{"rotate": {"angle": 30, "axis": [0, 1, 0]}}]}]})"));
    EXPECT_NEAR(box.colour[box.index(32, 32)].r, std::cos(std::numbers::pi / 6), 1e-12);

    // A torus lying in the xz plane seen from above: the top of its tube, straight below
    // x = R, faces up.
    auto torus = cast(parse(R"({"image": {"width": 200, "height": 200},
        "camera": {"projection": "orthographic", "eye": [0, 3, 0], "up": [0, 0, -1]},
        "lights": [{"position": [0, 0, 1, 0], "frame": "eye", "specular": [0, 0, 0]}],
        "objects": [{"mesh": {"torus": {"major_radius": 0.6, "minor_radius": 0.2}}, )" +
                            material + R"(}]})"));
    // Column 159 is x = -1 + 2 * 159.5 / 200 = 0.595, 0.005 from the ring: N.y = cos(asin(.025)).
    const double offset = -1 + 2 * (159 + 0.5) / 200 - 0.6;
    const double row_y = 1 - 2 * (99 + 0.5) / 200; // z = -0.005 in world (up is -z)
    const double off_ring = std::hypot(0.6 + offset, row_y) - 0.6;
    EXPECT_NEAR(torus.colour[torus.index(159, 99)].r,
                std::sqrt(1 - (off_ring / 0.2) * (off_ring / 0.2)), 1e-9);
    EXPECT_FALSE(torus.covered[torus.index(100, 100)]) << "the hole";
}

TEST(RayCast, NearAndFarClipAndTheNearestSurfaceWins) {
    // Two planes facing the camera (M = T1 T2: turned, then moved), 1 and 2 away; the near
    // one is clipped by near = 1.5.
    const std::string objects = R"("objects": [
        {"mesh": {"plane": {}}, "material": {"emission": [1, 0, 0], "diffuse": [0, 0, 0], "ambient": [0, 0, 0]},
         "transform": [{"translate": [0, 0, 2]}, {"rotate": {"angle": 90, "axis": [1, 0, 0]}}]},
        {"mesh": {"plane": {}}, "material": {"emission": [0, 1, 0], "diffuse": [0, 0, 0], "ambient": [0, 0, 0]},
         "transform": [{"translate": [0, 0, 1]}, {"rotate": {"angle": 90, "axis": [1, 0, 0]}}]}]})";
    const auto both = cast(parse(R"({"image": {"width": 8, "height": 8}, )" + objects));
    EXPECT_EQ(both.object[both.index(4, 4)], 0) << "z = 2 is nearer to the eye at z = 3";
    EXPECT_EQ(both.colour[both.index(4, 4)].r, 1);
    const auto clipped =
        cast(parse(R"({"image": {"width": 8, "height": 8}, "camera": {"near": 1.5}, )" + objects));
    EXPECT_EQ(clipped.object[clipped.index(4, 4)], 1);
}

TEST(RayCast, RefusesWhatItCannotCastExactly) {
    for (const char* text :
         {R"({"objects": [{"mesh": {"cylinder": {}}}]})",
          R"({"objects": [{"mesh": {"sphere": {}}, "material": {"diffuse": [1, 1, 1, 0.5]}}]})",
          R"({"objects": [{"mesh": {"sphere": {}}, "transform": [{"scale": [1, 0, 1]}]}]})"}) {
        EXPECT_TRUE(std::holds_alternative<std::string>(reference_raycast(parse(text)))) << text;
    }
}

TEST(ImageError, KnownErrorsAreMeasuredExactly) {
    // A 10 x 10 truth, fully covered by object 0, everywhere colour 0.5.
    raycast_image truth;
    truth.width = truth.height = 10;
    truth.colour.assign(100, {0.5, 0.5, 0.5, 1});
    truth.covered.assign(100, 1);
    truth.object.assign(100, 0);
    truth.depth.assign(100, 3);
    truth.regime.assign(100, 1);
    std::vector<float> render(400);
    for (std::size_t i = 0; i < 100; ++i) {
        render[4 * i] = render[4 * i + 1] = render[4 * i + 2] = 0.5f;
        render[4 * i + 3] = 1;
    }
    auto same = measure_error(truth, render);
    EXPECT_EQ(same.shaded_pixels, 100u);
    EXPECT_NEAR(same.rmse_levels, 0, 1e-9);
    EXPECT_EQ(same.silhouette_pixels, 0u);
    // Two levels off in red on one pixel: rmse sqrt(4 / 300), max 2, 1% over 1, none over 4.
    render[4 * 55] = float(0.5 + 2.0 / 255);
    auto one = measure_error(truth, render);
    EXPECT_NEAR(one.max_abs_levels, 2, 1e-4);
    EXPECT_NEAR(one.rmse_levels, std::sqrt(4.0 / 300), 1e-4);
    EXPECT_DOUBLE_EQ(one.fraction_over_1, 0.01);
    EXPECT_DOUBLE_EQ(one.fraction_over_4, 0);
    EXPECT_EQ(one.worst_x, 5u);
    EXPECT_EQ(one.worst_y, 5u);
    // An uncovered truth pixel makes its 3 x 3 neighbourhood silhouette; a NaN is counted.
    truth.covered[0] = 0;
    render[4 * 99 + 1] = std::nanf("");
    auto edge = measure_error(truth, render);
    EXPECT_EQ(edge.silhouette_pixels, 4u);
    EXPECT_EQ(edge.coverage_mismatches, 0u);
    EXPECT_EQ(edge.non_finite_samples, 1u);
    // Away from the silhouette, a pixel the render leaves empty is a coverage mismatch.
    render[4 * 77 + 3] = 0;
    EXPECT_EQ(measure_error(truth, render).coverage_mismatches, 1u);
    render[4 * 77 + 3] = 1;
    // A depth jump (a surface in front of another part of itself) is a silhouette too; a
    // change of regime (the N.L > 0 switch) puts its 3 x 3 neighbourhood apart.
    truth.depth[33] = 4;
    truth.regime[66] = 3;
    auto apart = measure_error(truth, render);
    EXPECT_EQ(apart.silhouette_pixels, 4u + 9u);
    EXPECT_EQ(apart.discontinuity_pixels, 9u);
    EXPECT_EQ(apart.shaded_pixels, 100u - 13u - 9u);
}

} // namespace
} // namespace halfway::test

namespace halfway::test {
namespace {

// Newell's teapot (size 1: Newell's frame scaled by 1 / 3.15 about (0.217, 0, 1.575), z up
// becoming y), where its surface is known in closed form: the knob's top (the collapsed patch
// corner, y = 0.5), the base's centre (the other one, y = -0.5) and the front of the body's
// widest circle (Newell's radius 2 at height 0.9), each straight on along the axis of a
// one-pixel orthographic camera 5 away.
TEST(RayCast, TheTeapotWhereItsSurfaceIsKnown) {
    const double axis_x = -0.217 / 3.15;
    const double widest_y = (0.9 - 1.575) / 3.15;
    struct view {
        glm::dvec3 eye, at, up;
        double depth;
        int part;
    };
    const view views[] = {
        {{axis_x, 5.5, 0}, {axis_x, 0, 0}, {0, 0, -1}, 5.0, 3},
        {{axis_x, -5.5, 0}, {axis_x, 0, 0}, {0, 0, -1}, 5.0, 0},
        {{axis_x, widest_y, 5}, {axis_x, widest_y, 0}, {0, 1, 0}, 5 - 2 / 3.15, 0},
    };
    for (const auto& v : views) {
        char text[512];
        std::snprintf(
            text, sizeof text,
            R"({"image": {"width": 1, "height": 1}, "camera": {"eye": [%.17g, %.17g, %.17g],
            "at": [%.17g, %.17g, %.17g], "up": [%g, %g, %g], "projection": "orthographic",
            "left": -0.01, "right": 0.01, "bottom": -0.01, "top": 0.01},
            "objects": [{"mesh": {"teapot": {}}}]})",
            v.eye.x, v.eye.y, v.eye.z, v.at.x, v.at.y, v.at.z, v.up.x, v.up.y, v.up.z);
        const auto image = cast(parse(text));
        SCOPED_TRACE(text);
        ASSERT_TRUE(image.covered[0]);
        EXPECT_NEAR(image.depth[0], v.depth, 1e-12);
        EXPECT_EQ(image.part[0], v.part);
    }
}

} // namespace
} // namespace halfway::test
