// Accuracy against the exact ground truth (tests/support/reference_raycast.hpp: exact
// geometry, double precision, per pixel) and the hard cases of the accuracy issue. Every image
// is read back as float, so quantization hides nothing, and every float read-back is checked
// for NaN and Inf. Budgets are in 8-bit levels on the pixels that shading alone decides
// (image_error.hpp); each was measured on Mesa llvmpipe 22.3.6 and is stated with its margin.

#include "image_error.hpp"
#include "reference_lighting.hpp"
#include "reference_raycast.hpp"
#include "scene_test_support.hpp"

#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/geometry/mesh_builder.hpp>
#include <halfway/renderer/gl/scene_renderer.hpp>
#include <halfway/renderer/prediction/auto_tessellation.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

namespace protocol = halfway::protocol;
namespace renderer = halfway::renderer;
namespace test = halfway::test;

protocol::scene parse(const std::string& text) {
    return test::parse_valid_scene(text);
}

std::size_t non_finite(const renderer::image& picture) {
    std::size_t count = 0;
    for (const float v : picture.samples_float) {
        count += std::isfinite(v) ? 0 : 1;
    }
    return count;
}

class Accuracy : public test::shared_renderer_test {
protected:
    // The render of `scene` (float samples of the clamped colours over a transparent
    // background, whose alpha is coverage) against its ray-cast truth.
    test::error_stats against_truth(protocol::scene scene) {
        scene.image.background.a = 0;
        auto rendered =
            shared_renderer().render(scene, {.float_samples = true, .clamp_colour = true});
        if (!rendered.picture) {
            ADD_FAILURE() << rendered.error;
            return {};
        }
        EXPECT_EQ(rendered.picture->channels, 4u);
        auto truth = test::reference_raycast(scene, true);
        if (const auto* error = std::get_if<std::string>(&truth)) {
            ADD_FAILURE() << *error;
            return {};
        }
        auto stats = test::measure_error(std::get<test::raycast_image>(truth),
                                         rendered.picture->samples_float);
        // HALFWAY_ACCURACY_VERBOSE=1 prints every measurement (how the budgets were set).
        if (std::getenv("HALFWAY_ACCURACY_VERBOSE") != nullptr) {
            std::printf("  measured: %s\n", stats.summary().c_str());
        }
        return stats;
    }

    // Renders in float, clamped and unclamped; returns the number of NaN / Inf samples.
    std::size_t non_finite_samples(const protocol::scene& scene) {
        std::size_t count = 0;
        for (const bool clamp : {true, false}) {
            auto rendered =
                shared_renderer().render(scene, {.float_samples = true, .clamp_colour = clamp});
            if (!rendered.picture) {
                ADD_FAILURE() << rendered.error;
                return 1;
            }
            count += non_finite(*rendered.picture);
        }
        return count;
    }

    // Worst per-vertex difference from the CPU reference (vertex stage captured), in levels.
    double worst_vertex_levels(const protocol::scene& scene) {
        double worst = 0;
        for (std::size_t i = 0; i < scene.objects.size(); ++i) {
            const auto captured = shared_renderer().capture_vertex_colours(scene, i);
            if (const auto* error = std::get_if<std::string>(&captured)) {
                ADD_FAILURE() << *error;
                return 1e9;
            }
            const auto& colours = std::get<std::vector<glm::vec4>>(captured);
            const auto mesh = renderer::build_mesh(scene.objects[i].shape);
            for (std::size_t v = 0; v < colours.size(); ++v) {
                const glm::dvec4 expected = test::reference_vertex_colour(
                    scene, scene.objects[i], mesh.positions[v], mesh.normals[v]);
                for (int c = 0; c < 3; ++c) {
                    const double error = 255 * std::abs(double(colours[v][c]) - expected[c]);
                    worst = std::isfinite(error) ? std::max(worst, error) : 1e9;
                }
            }
        }
        return worst;
    }
};

// A sphere and a floor under each light kind, both models, both projections, fragment shading
// of a fine tessellation: what remains is float arithmetic and the chords of 256 x 128 facets.
TEST_F(Accuracy, FragmentShadingMeetsTheRayCastTruthForEveryLightModelAndProjection) {
    const std::vector<std::string> lights{
        R"({"position": [1, 2, 3, 0], "diffuse": [0.7, 0.7, 0.7], "specular": [0.5, 0.5, 0.5]})",
        R"({"position": [1.5, 2, 2, 1], "attenuation": [0.5, 0.2, 0.1], "diffuse": [0.9, 0.8, 0.7], "specular": [0.4, 0.4, 0.4]})",
        R"({"position": [0, 3, 1, 1], "spot": {"direction": [0, -1, -0.3], "cutoff": 40, "exponent": 8}, "diffuse": [1, 1, 1], "specular": [0.5, 0.5, 0.5]})",
    };
    for (const auto& light : lights) {
        for (const char* model : {"blinn-phong", "phong"}) {
            for (const char* projection : {"perspective", "orthographic"}) {
                const std::string text =
                    std::string(R"({"image": {"width": 160, "height": 120}, "shading": "fragment",
                    "model": ")") +
                    model + R"(", "camera": {"eye": [0, 1, 4], "at": [0, 0, 0],
                    "projection": ")" +
                    projection + R"("}, "ambient": [0.05, 0.05, 0.05],
                    "lights": [)" +
                    light + R"(],
                    "materials": {"m": {"diffuse": [0.6, 0.5, 0.4], "specular": [0.5, 0.5, 0.5], "shininess": 40}},
                    "objects": [{"mesh": {"sphere": {"slices": 256, "stacks": 128}}, "material": "m"},
                                {"mesh": {"plane": {"size": [6, 6]}}, "material": "m",
                                 "transform": [{"translate": [0, -1, 0]}]}]})";
                const auto stats = against_truth(parse(text));
                SCOPED_TRACE(light + " " + model + " " + projection);
                EXPECT_EQ(stats.non_finite_samples, 0u);
                EXPECT_GT(stats.shaded_pixels, 8000u);
                // Measured at most 0.07 levels (rmse at most 0.007): budget 1 level.
                EXPECT_LE(stats.max_abs_levels, 1.0) << stats.summary();
                EXPECT_LE(stats.rmse_levels, 0.1) << stats.summary();
                EXPECT_EQ(stats.coverage_mismatches, 0u) << stats.summary();
            }
        }
    }
}

// Gouraud's error comes from the vertex spacing: it must fall as the tessellation grows, and
// the default scene's own tessellation (64 x 32) stays within the numbers docs/accuracy.md
// quotes.
TEST_F(Accuracy, VertexShadingErrorFallsWithTessellation) {
    double previous = 1e9;
    for (const int slices : {16, 64, 256}) {
        auto default_scene = parse(std::string(protocol::default_scene_json()));
        auto& sphere = std::get<protocol::sphere>(default_scene.objects.front().shape);
        sphere.slices = std::uint32_t(slices);
        sphere.stacks = std::uint32_t(slices / 2);
        const auto stats = against_truth(default_scene);
        EXPECT_LT(stats.rmse_levels, previous / 2) << slices << ": " << stats.summary();
        previous = stats.rmse_levels;
        if (slices == 64) {
            // Measured rmse 0.50, max 7.2 levels.
            EXPECT_LE(stats.rmse_levels, 0.6) << stats.summary();
            EXPECT_LE(stats.max_abs_levels, 8.0) << stats.summary();
        }
    }
}

// The hard cases of the accuracy issue that have an exact surface: each rendered with fragment
// shading and compared with the ray-cast truth, and with vertex shading compared per vertex
// with the CPU reference; none may produce NaN or Inf anywhere, clamped or not.
struct hard_case {
    const char* name;
    std::string scene; // fragment shading is set by the test
    // Budgets on the pixels shading alone decides, in levels (the pixels next to the
    // equation's own discontinuities - the N.L > 0 switch of the specular term, a spot's cone
    // edge - are left out by the metric: no renderer converges there). The one case whose
    // failure is not shading bounds the fraction of pixels more than 4 levels off instead.
    double max_abs_levels = 1.0;
    double max_fraction_over_4 = 0.0;
};

std::string on_floor(const std::string& lights, const std::string& material,
                     const std::string& camera = R"("eye": [0, 2, 4], "at": [0, 0, 0])") {
    return R"({"image": {"width": 128, "height": 96}, "camera": {)" + camera +
           R"(}, "ambient": [0.05, 0.05, 0.05], "lights": [)" + lights +
           R"(], "materials": {"m": )" + material +
           R"(}, "objects": [{"mesh": {"sphere": {"slices": 192, "stacks": 96}}, "material": "m"},
               {"mesh": {"plane": {"size": [8, 8], "divisions": [8, 8]}}, "material": "m",
                "transform": [{"translate": [0, -1, 0]}]}]})";
}

const std::string shiny =
    R"({"diffuse": [0.5, 0.4, 0.3], "specular": [0.4, 0.4, 0.4], "shininess": 30})";

std::vector<hard_case> hard_cases() {
    return {
        // The light exactly at the sphere's top pole, a vertex: L = N there.
        {"light exactly at a vertex", on_floor(R"({"position": [0, 1, 0, 1]})", shiny)},
        // L + V = 0: a directional light from behind the sphere, straight at the orthographic
        // camera: no specular anywhere, the visible side gets only ambient.
        {"L + V = 0",
         on_floor(R"({"position": [0, 0, -1, 0], "ambient": [0.1, 0.1, 0.1]})", shiny,
                  R"("projection": "orthographic", "eye": [0, 0, 4], "at": [0, 0, 0])")},
        // Grazing light: N.L = 1e-7 on the floor.
        {"grazing light, N.L = 1e-7",
         on_floor(R"({"position": [1, 1e-7, 0, 0], "specular": [1, 1, 1]})", shiny)},
        // Shininess 0: 0^0 = 1, so the specular term is whole wherever N.L > 0, including
        // where N.H is 0; it switches off at the terminator (a discontinuity).
        {"shininess 0 where N.H = 0",
         on_floor(R"({"position": [1, 0.5, 0.2, 0]})",
                  R"({"diffuse": [0.3, 0.3, 0.3], "specular": [0.5, 0.5, 0.5], "shininess": 0})")},
        // Huge exponents: a highlight narrower than a pixel.
        {"shininess 1e4",
         on_floor(
             R"({"position": [0.5, 2, 1, 1]})",
             R"({"diffuse": [0.3, 0.3, 0.3], "specular": [0.6, 0.6, 0.6], "shininess": 1e4})")},
        {"shininess 1e6",
         on_floor(
             R"({"position": [0.5, 2, 1, 1]})",
             R"({"diffuse": [0.3, 0.3, 0.3], "specular": [0.6, 0.6, 0.6], "shininess": 1e6})")},
        // Spots: cutoff 0, 90 and 180, exponents 0 and 1000.
        // Cutoff 0 lights only the points exactly on the axis: none of the pixel centres or
        // vertices here (on the axis itself float and double may disagree: it is the edge of
        // the cone), so the light adds nothing, not even its ambient term.
        {"spot cutoff 0",
         on_floor(
             R"({"position": [0.1, 3, 0.05, 1], "spot": {"direction": [0, -1, 0], "cutoff": 0}})",
             shiny)},
        {"spot cutoff 0, exponent 1000",
         on_floor(
             R"({"position": [0.1, 3, 0.05, 1], "spot": {"direction": [0, -1, 0], "cutoff": 0, "exponent": 1000}})",
             shiny)},
        {"spot cutoff 180, exponent 0 (no cone: no spot)",
         on_floor(R"({"position": [1, 2, 2, 1], "spot": {"direction": [0, -1, 0], "cutoff": 180}})",
                  shiny)},
        {"spot cutoff 90, exponent 0",
         on_floor(
             R"({"position": [0.5, 1.5, 0.5, 1], "spot": {"direction": [0, -1, 0], "cutoff": 90}})",
             shiny)},
        {"spot cutoff 90, exponent 1000",
         on_floor(
             R"({"position": [0, 3, 0, 1], "spot": {"direction": [0, -1, 0], "cutoff": 90, "exponent": 1000}})",
             shiny)},
        {"spot cutoff 180, exponent 1000 (no cone: no spot)",
         on_floor(
             R"({"position": [1, 2, 2, 1], "spot": {"direction": [0, -1, 0], "cutoff": 180, "exponent": 1000}})",
             shiny)},
        {"spot cutoff 30, exponent 1000",
         on_floor(
             R"({"position": [0, 3, 0, 1], "spot": {"direction": [0, -1, 0], "cutoff": 30, "exponent": 1000}})",
             shiny)},
        // Attenuation with a huge quadratic term, and colours summing far above 1.
        {"huge quadratic attenuation",
         on_floor(
             R"({"position": [0, 2, 1, 1], "attenuation": [1e-6, 0, 1e12], "diffuse": [1e9, 1e9, 1e9]})",
             shiny)},
        {"colours far above 1",
         on_floor(
             R"({"position": [1, 2, 3, 0], "diffuse": [1e3, 1e3, 1e3], "specular": [50, 50, 50]})",
             shiny)},
        // Mirror transforms keep normals outward.
        {"mirror transform",
         R"({"image": {"width": 128, "height": 96}, "lights": [{"position": [1, 2, 3, 0]}],
             "objects": [{"mesh": {"sphere": {"slices": 192, "stacks": 96}}, "material": {"specular": [0.5, 0.5, 0.5], "shininess": 20},
                          "transform": [{"scale": [-1, 1, 1]}, {"rotate": {"angle": 30, "axis": [0, 1, 0]}}]},
                         {"mesh": {"box": {"size": [1, 1, 1]}}, "transform": [{"scale": [1, -1, -1]}, {"translate": [1.5, 0, 0]}]}]})"},
        // Non-uniform scale 1e3 : 1e-3: a pancake seen from above at an angle. Its normals
        // are right everywhere (the normal matrix); what fails is depth: near the rim the shell
        // is thinner (2e-5 at a radius of 1000) than float32 resolves positions of that size
        // (6e-5), so the unlit bottom face wins the depth test on a few pixels (3 of 4324
        // measured; the equation has no back-face culling, its faces are two-sided).
        {"non-uniform scale 1e3 : 1e-3",
         R"({"image": {"width": 128, "height": 96},
             "camera": {"projection": "orthographic", "eye": [0, 3000, 3000], "at": [0, 0, 0],
                        "left": -1400, "right": 1400, "bottom": -1050, "top": 1050, "far": 10000},
             "lights": [{"position": [1, 2, 3, 0]}],
             "objects": [{"mesh": {"sphere": {"slices": 192, "stacks": 96}},
                          "material": {"specular": [0.5, 0.5, 0.5], "shininess": 20},
                          "transform": [{"scale": [1e3, 1e-3, 1e3]}]}]})",
         1e9, 0.001},
        // Back faces: the floor seen from below, lit from above (N.L > 0 with the floor's own
        // normal: the equation has no two-sided lighting) and from below (unlit but ambient).
        {"back-facing triangles",
         on_floor(
             R"({"position": [0, 3, 0, 1], "ambient": [0.1, 0.1, 0.1]}, {"position": [2, -3, 0, 1], "diffuse": [0, 0, 1]})",
             shiny, R"("eye": [0.5, -3, 4], "at": [0, 0, 0])")},
        // near 1e-4, far 1e6: two planes 1e-3 apart at a distance of 100; the nearer one
        // everywhere (reversed-Z float depth).
        {"near 1e-4, far 1e6, surfaces 1e-3 apart at 100",
         R"({"image": {"width": 64, "height": 64}, "camera": {"near": 1e-4, "far": 1e6},
             "lights": [{"position": [0.2, 0.3, 1, 0]}],
             "objects": [{"mesh": {"plane": {"size": [400, 400]}}, "material": {"diffuse": [0.2, 0.9, 0.2]},
                          "transform": [{"translate": [0, 0, -97.001]}, {"rotate": {"angle": 90, "axis": [1, 0, 0]}}]},
                         {"mesh": {"plane": {"size": [400, 400]}}, "material": {"diffuse": [0.9, 0.2, 0.2]},
                          "transform": [{"translate": [0, 0, -97]}, {"rotate": {"angle": 90, "axis": [1, 0, 0]}}]}]})"},
        // The whole scene moved by 1e7 (camera, light, object): against its own exact truth.
        {"a scene moved by 1e7",
         R"({"image": {"width": 128, "height": 128},
             "camera": {"eye": [10000000, 10000000.5, 10000003], "at": [10000000, 10000000, 10000000]},
             "lights": [{"position": [10000001, 10000002, 10000003, 1], "specular": [1, 1, 1]}],
             "objects": [{"mesh": {"sphere": {"slices": 192, "stacks": 96}},
                          "material": {"diffuse": [1, 0.8, 0], "specular": [1, 1, 1], "shininess": 40},
                          "transform": [{"translate": [10000000, 10000000, 10000000]}]}]})"},
    };
}

TEST_F(Accuracy, HardCasesMeetTheReferences) {
    for (const auto& item : hard_cases()) {
        SCOPED_TRACE(item.name);
        auto scene = parse(item.scene);
        scene.shading = protocol::shading_mode::fragment;
        EXPECT_EQ(non_finite_samples(scene), 0u);
        const auto stats = against_truth(scene);
        EXPECT_EQ(stats.non_finite_samples, 0u);
        EXPECT_GT(stats.shaded_pixels, 1000u) << stats.summary();
        EXPECT_LE(stats.max_abs_levels, item.max_abs_levels) << stats.summary();
        EXPECT_LE(stats.fraction_over_4, item.max_fraction_over_4) << stats.summary();
        EXPECT_EQ(stats.coverage_mismatches, 0u) << stats.summary();
        scene.shading = protocol::shading_mode::vertex;
        EXPECT_EQ(non_finite_samples(scene), 0u);
        EXPECT_LE(worst_vertex_levels(scene), 1.0);
    }
}

// 8-bit renders of two scenes: the fraction of samples more than `levels` apart (and NaN-free
// float renders of both).
double fraction_apart(renderer::scene_renderer& r, const protocol::scene& a,
                      const protocol::scene& b, int levels) {
    const auto first = r.render(a);
    const auto second = r.render(b);
    if (!first.picture || !second.picture ||
        first.picture->samples_8bit.size() != second.picture->samples_8bit.size()) {
        ADD_FAILURE() << first.error << second.error;
        return 1;
    }
    std::size_t apart = 0;
    const auto& x = first.picture->samples_8bit;
    const auto& y = second.picture->samples_8bit;
    for (std::size_t i = 0; i < x.size(); ++i) {
        apart += std::abs(int(x[i]) - int(y[i])) > levels ? 1 : 0;
    }
    return double(apart) / double(x.size());
}

// The whole default scene scaled by 1e-6 and by 1e6 (objects, camera, light, near and far):
// the same image as at scale 1, and the same error against the ray-cast truth.
TEST_F(Accuracy, ObjectScalesOf1eMinus6And1e6RenderLikeScale1) {
    const auto make = [](double k) {
        char text[1400];
        std::snprintf(text, sizeof text, R"({"image": {"width": 160, "height": 160},
            "camera": {"eye": [0, 0, %.17g], "near": %.17g, "far": %.17g}, "shading": "fragment",
            "lights": [{"position": [%.17g, %.17g, %.17g, 1], "ambient": [1, 0, 0, 1],
                        "diffuse": [1, 0, 0, 1], "specular": [1, 0, 0, 1]}],
            "materials": {"gold": {"ambient": [0.2, 0.2, 0.2, 1], "diffuse": [1, 0.8, 0, 1],
                                   "specular": [1, 1, 1, 1], "shininess": 100}},
            "objects": [{"mesh": {"sphere": {"slices": 128, "stacks": 64}}, "material": "gold",
                         "transform": [{"scale": [%.17g, %.17g, %.17g]}]}]})",
                      3 * k, 0.1 * k, 100 * k, k, 2 * k, 3 * k, k, k, k);
        return parse(text);
    };
    const auto unit = make(1);
    for (const double k : {1e-6, 1e6}) {
        SCOPED_TRACE(k);
        const auto scaled = make(k);
        EXPECT_EQ(non_finite_samples(scaled), 0u);
        EXPECT_LE(fraction_apart(shared_renderer(), unit, scaled, 1), 0.001);
        const auto stats = against_truth(scaled);
        // Measured max 0.38 levels at both scales (rmse 0.03).
        EXPECT_LE(stats.max_abs_levels, 1.0) << stats.summary();
        EXPECT_LE(stats.fraction_over_1, 0.001) << stats.summary();
    }
}

// A point light at w = 1e-30 is as good as the directional light at w = 0.
TEST_F(Accuracy, LightAtWOf1eMinus30MatchesTheDirectionalLight) {
    const std::string base =
        R"({"image": {"width": 128, "height": 128}, "lights": [{"position": [1, 2, 3, )";
    const std::string rest =
        R"(], "specular": [1, 1, 1]}], "objects": [{"mesh": {"sphere": {"slices": 64, "stacks": 32}},
        "material": {"specular": [0.5, 0.5, 0.5], "shininess": 30}}]})";
    for (const char* shading : {"vertex", "fragment"}) {
        auto almost = parse(base + "1e-30" + rest);
        auto directional = parse(base + "0" + rest);
        almost.shading = directional.shading = std::string(shading) == "vertex"
                                                   ? protocol::shading_mode::vertex
                                                   : protocol::shading_mode::fragment;
        EXPECT_EQ(non_finite_samples(almost), 0u) << shading;
        EXPECT_EQ(fraction_apart(shared_renderer(), almost, directional, 1), 0.0) << shading;
    }
}

// 1 x 1: the one pixel is the ray-cast truth at the image centre; the largest image the
// default limits allow (4096 x 4096) renders without a NaN and its centre and corners too.
TEST_F(Accuracy, OneByOneAndTheLargestImage) {
    for (const std::uint32_t size : {1u, 4096u}) {
        SCOPED_TRACE(size);
        auto scene = parse(std::string(protocol::default_scene_json()));
        scene.image.width = scene.image.height = size;
        scene.shading = protocol::shading_mode::fragment;
        scene.image.background.a = 0;
        auto rendered =
            shared_renderer().render(scene, {.float_samples = true, .clamp_colour = true});
        ASSERT_TRUE(rendered.picture) << rendered.error;
        EXPECT_EQ(non_finite(*rendered.picture), 0u);
        auto truth = std::get<test::raycast_image>(test::reference_raycast(scene, true));
        const std::uint32_t centre = size / 2;
        for (const auto& [x, y] :
             {std::pair{centre, centre}, std::pair{0u, 0u}, std::pair{size - 1, size - 1}}) {
            const std::size_t at = truth.index(x, y);
            for (int c = 0; c < 4; ++c) {
                EXPECT_NEAR(rendered.picture->samples_float[4 * at + std::size_t(c)],
                            truth.colour[at][c], 1.0 / 255)
                    << x << ", " << y << " channel " << c;
            }
        }
    }
}

// A non-planar quad, flat shaded: its colour is the reference's with Newell's normal, which
// here differs visibly from the normal of its first corner (the naive choice).
TEST_F(Accuracy, NonPlanarPolygonsAreLitWithNewellsNormal) {
    const auto scene = parse(R"({"image": {"width": 64, "height": 64},
        "camera": {"projection": "orthographic"},
        "lights": [{"position": [0.3, 0.2, 1, 0]}],
        "objects": [{"mesh": {"positions": [-0.8, -0.8, 0, 0.8, -0.8, 0, 0.8, 0.8, 0.6, -0.8, 0.8, 0],
                              "faces": [[0, 1, 2, 3]], "normals_mode": "flat"},
                     "material": {"diffuse": [0.9, 0.9, 0.9], "ambient": [0, 0, 0]}}]})");
    const auto& mesh = std::get<protocol::explicit_mesh>(scene.objects[0].shape);
    std::vector<glm::dvec3> p;
    for (std::size_t i = 0; i < 4; ++i) {
        p.push_back({mesh.positions[3 * i], mesh.positions[3 * i + 1], mesh.positions[3 * i + 2]});
    }
    glm::dvec3 newell(0);
    for (std::size_t i = 0; i < 4; ++i) {
        const auto& a = p[i];
        const auto& b = p[(i + 1) % 4];
        newell += glm::dvec3((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x),
                             (a.x - b.x) * (a.y + b.y));
    }
    const glm::dvec3 naive = glm::cross(p[1] - p[0], p[3] - p[0]);
    const auto lights = test::reference_lights(scene);
    const glm::dmat4 view = test::reference_view(scene.view);
    const auto shade = [&](glm::dvec3 n) {
        const glm::dvec3 eye_normal = glm::dmat3(view) * n;
        return test::reference_shade_eye(scene, lights, scene.objects[0].surface, {0, 0, -3},
                                         eye_normal);
    };
    const double with_newell = shade(newell).r;
    const double with_naive = shade(naive).r;
    ASSERT_GT(std::abs(with_newell - with_naive) * 255, 5) << "the case must tell them apart";
    const auto rendered = shared_renderer().render(scene);
    ASSERT_TRUE(rendered.picture) << rendered.error;
    const auto& picture = *rendered.picture;
    const int centre = picture.samples_8bit[(32 * 64 + 32) * picture.channels];
    EXPECT_NEAR(centre, int(test::reference_channel(with_newell)), 1);
    EXPECT_GT(std::abs(centre - int(test::reference_channel(with_naive))), 4);
}

// Zero-area faces inside a mesh change nothing: not the image, not the smooth normals.
TEST_F(Accuracy, ZeroAreaFacesInsideAMeshChangeNothing) {
    const std::string head = R"({"image": {"width": 64, "height": 64},
        "lights": [{"position": [0.3, 0.2, 1, 0]}],
        "objects": [{"mesh": {"positions": [-1, -1, 0, 1, -1, 0.2, 1, 1, 0, -1, 1, 0.3, 0, 0, 0.5],
                              "triangles": [0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4)";
    const auto clean =
        parse(head + R"(]}, "material": {"specular": [0.5, 0.5, 0.5], "shininess": 10}}]})");
    // A sliver with a repeated vertex and one with three collinear ones.
    const auto with_zero_area = parse(
        head +
        R"(, 4, 4, 1, 0, 1, 1]}, "material": {"specular": [0.5, 0.5, 0.5], "shininess": 10}}]})");
    EXPECT_EQ(non_finite_samples(with_zero_area), 0u);
    EXPECT_EQ(fraction_apart(shared_renderer(), clean, with_zero_area, 0), 0.0);
}

// "auto" slices and stacks: the choice meets its budget against the exact truth (on 99.9% of
// the pixels shading decides; docs/accuracy.md), in both shading modes, for a sphere and a
// torus, and a tighter budget buys more triangles.
TEST_F(Accuracy, AutoTessellationMeetsItsBudget) {
    const std::string lights = R"("lights": [{"position": [1, 2, 3, 1], "specular": [1, 1, 1]}])";
    const std::string material =
        R"("material": {"diffuse": [0.5, 0.4, 0.3], "specular": [0.45, 0.45, 0.45], "shininess": 20})";
    const std::vector<std::pair<std::string, double>> scenes{
        {R"({"shading": "vertex", )" + lights +
             R"(, "objects": [{"mesh": {"sphere": {"slices": "auto", "stacks": "auto"}}, )" +
             material + "}]}",
         1.0},
        {R"({"shading": "fragment", )" + lights +
             R"(, "objects": [{"mesh": {"sphere": {"slices": "auto", "stacks": "auto", "max_error": 0.5}}, )" +
             material + "}]}",
         0.5},
        {R"({"shading": "fragment", "camera": {"eye": [0, 2, 2.5]}, )" + lights +
             R"(, "objects": [{"mesh": {"torus": {"slices": "auto", "stacks": "auto"}}, )" +
             material + "}]}",
         1.0},
    };
    for (const auto& [text, budget] : scenes) {
        SCOPED_TRACE(text);
        auto scene = parse(text);
        const auto choices = renderer::resolve_auto_tessellation(scene);
        ASSERT_EQ(choices.size(), 1u);
        EXPECT_TRUE(choices[0].meets_budget) << renderer::describe(choices);
        const auto stats = against_truth(scene);
        EXPECT_LE(stats.p999_levels, budget)
            << renderer::describe(choices) << ": " << stats.summary();
        EXPECT_LT(std::uint64_t{choices[0].slices} * choices[0].stacks, 1024u * 512u);
    }
}

// The Halfway-Error header's prediction (renderer::predict_shading_error) against the error
// measured on the ray-cast truth, for the accuracy suite's scenes: the default scene at fixed
// tessellations in both shading modes, and the "auto" scenes above. The stated tolerance
// (docs/protocol.md, docs/accuracy.md): the prediction bounds the measurement (the max
// against the 99.9th percentile the budget is judged by, the RMS against the RMSE), and is no
// looser than 4x it for the max and 8x for the RMS, plus 0.1 level (so a prediction of 255
// everywhere fails). Measured on llvmpipe: max 1.6x to 3.0x, RMS 1.45x to 6.3x (the fitted
// fragment maximum is the loose one).
TEST_F(Accuracy, PredictedShadingErrorBoundsTheMeasuredError) {
    constexpr double kMaxLooseness = 4;
    constexpr double kRmsLooseness = 8;
    constexpr double kFloorLevels = 0.1;
    const std::string lights = R"("lights": [{"position": [1, 2, 3, 1], "specular": [1, 1, 1]}])";
    const std::string material =
        R"("material": {"diffuse": [0.5, 0.4, 0.3], "specular": [0.45, 0.45, 0.45], "shininess": 20})";
    std::vector<std::string> scenes;
    for (const char* shading : {"vertex", "fragment"}) {
        // Under Gouraud 32, 64 and 128 slices are measured as drawn (at most the finer reference
        // grid's 128 x 64 cells), 256 extrapolated from the reference grids.
        for (const int slices : {32, 64, 128, 256}) {
            scenes.push_back(std::string(R"({"shading": ")") + shading + R"(", )" + lights +
                             R"(, "objects": [{"mesh": {"sphere": {"slices": )" +
                             std::to_string(slices) + R"(, "stacks": )" +
                             std::to_string(slices / 2) + "}}, " + material + "}]}");
        }
        scenes.push_back(
            std::string(R"({"shading": ")") + shading + R"(", )" + lights +
            R"(, "objects": [{"mesh": {"sphere": {"slices": "auto", "stacks": "auto"}}, )" +
            material + "}]}");
        scenes.push_back(std::string(R"({"shading": ")") + shading +
                         R"(", "camera": {"eye": [0, 2, 2.5]}, )" + lights +
                         R"(, "objects": [{"mesh": {"torus": {"slices": 96, "stacks": 48}}, )" +
                         material + "}]}");
    }
    for (const auto& text : scenes) {
        SCOPED_TRACE(text);
        auto scene = parse(text);
        const auto predicted = renderer::predict_shading_error(scene);
        ASSERT_TRUE(predicted.has_value());
        renderer::resolve_auto_tessellation(scene);
        EXPECT_EQ(renderer::describe(renderer::predict_shading_error(scene)),
                  renderer::describe(predicted))
            << "the prediction is the same before and after \"auto\" is resolved";
        const auto stats = against_truth(scene);
        if (std::getenv("HALFWAY_ACCURACY_VERBOSE") != nullptr) {
            std::printf("  predicted %s, measured p999 %.3g max %.3g rmse %.3g\n",
                        renderer::describe(predicted).c_str(), stats.p999_levels,
                        stats.max_abs_levels, stats.rmse_levels);
        }
        EXPECT_LE(stats.p999_levels, predicted->max_levels) << stats.summary();
        EXPECT_LE(stats.rmse_levels, predicted->rms_levels) << stats.summary();
        EXPECT_LE(predicted->max_levels, kMaxLooseness * stats.p999_levels + kFloorLevels)
            << stats.summary();
        EXPECT_LE(predicted->rms_levels, kRmsLooseness * stats.rmse_levels + kFloorLevels)
            << stats.summary();
    }
}

// Newell's teapot against its own patches: the ray-cast truth intersects the Bezier patches
// exactly (tests/support/reference_raycast.cpp), the render draws subdivisions^2 cells of each.
// Both shading modes, fixed subdivisions and "auto": the error falls as the cells shrink, the
// finest fixed one is within about a level per fragment, "auto" meets its budget (Gouraud's
// predictor caps at 128, the conservative side), and the prediction (Halfway-Error) bounds the
// measurement at every fixed count. HALFWAY_ACCURACY_VERBOSE=1
// prints the table of docs/accuracy.md ("Newell's teapot").
TEST_F(Accuracy, TeapotAgainstItsPatches) {
    const std::string head =
        R"({"image": {"width": 240, "height": 180}, "camera": {"eye": [1.1, 1.3, 2.4], "at": [0, -0.05, 0], "fovy": 40},
        "lights": [{"position": [1, 2, 3, 1], "specular": [1, 1, 1]}],
        "materials": {"m": {"diffuse": [0.5, 0.4, 0.3], "specular": [0.45, 0.45, 0.45], "shininess": 20}},
        "shading": ")";
    // The truth depends on neither the subdivisions nor the shading mode: cast once.
    auto truth_scene =
        parse(head + R"(fragment", "objects": [{"mesh": {"teapot": {}}, "material": "m"}]})");
    truth_scene.image.background.a = 0;
    const auto cast = test::reference_raycast(truth_scene, true);
    ASSERT_TRUE(std::holds_alternative<test::raycast_image>(cast)) << std::get<std::string>(cast);
    const auto& truth = std::get<test::raycast_image>(cast);
    for (const char* shading : {"vertex", "fragment"}) {
        double previous = 1e9;
        for (const char* subdivisions : {"4", "8", "16", "32", "\"auto\""}) {
            SCOPED_TRACE(std::string(shading) + " " + subdivisions);
            auto scene =
                parse(head + shading + R"(", "objects": [{"mesh": {"teapot": {"subdivisions": )" +
                      subdivisions + R"(}}, "material": "m"}]})");
            const auto predicted = renderer::predict_shading_error(scene);
            ASSERT_TRUE(predicted.has_value());
            const auto choices = renderer::resolve_auto_tessellation(scene);
            scene.image.background.a = 0;
            const auto rendered =
                shared_renderer().render(scene, {.float_samples = true, .clamp_colour = true});
            ASSERT_TRUE(rendered.picture) << rendered.error;
            const auto stats = test::measure_error(truth, rendered.picture->samples_float);
            if (std::getenv("HALFWAY_ACCURACY_VERBOSE") != nullptr) {
                std::printf("  teapot %s %s%s: predicted %s; measured %s\n", shading, subdivisions,
                            choices.empty() ? "" : (" -> " + renderer::describe(choices)).c_str(),
                            renderer::describe(predicted).c_str(), stats.summary().c_str());
            }
            EXPECT_EQ(stats.non_finite_samples, 0u);
            EXPECT_GT(stats.shaded_pixels, 6000u);
            EXPECT_LE(stats.coverage_mismatches, 20u) << stats.summary();
            if (!choices.empty()) {
                // Gouraud's predictor is the conservative one (docs/accuracy.md): it caps.
                EXPECT_TRUE(choices[0].meets_budget || std::string(shading) == "vertex")
                    << renderer::describe(choices);
                EXPECT_LE(stats.p999_levels, 1.0)
                    << renderer::describe(choices) << ": " << stats.summary();
                continue;
            }
            EXPECT_LT(stats.p999_levels, previous) << stats.summary();
            previous = stats.p999_levels;
            EXPECT_LE(stats.p999_levels, predicted->max_levels) << stats.summary();
            EXPECT_LE(stats.rmse_levels, predicted->rms_levels) << stats.summary();
            if (std::string(shading) == "fragment" && std::string(subdivisions) == "32") {
                // Measured p99.9 1.09, max 1.73 (one spot on the lid).
                EXPECT_LE(stats.p999_levels, 1.5) << stats.summary();
                EXPECT_LE(stats.max_abs_levels, 2.5) << stats.summary();
            }
        }
    }
}

// The teapot's degenerate corners, where one edge of a patch is a single point and dS/du
// vanishes: the knob's top seen straight from above and the base's centre straight from below,
// zoomed in (orthographic, 0.08 wide, 48 x 48) and lit at an angle so that a wrong normal there
// shows. Both shading modes against the exact patches: no NaN, within a level on every pixel
// shading decides (the apex copies of the vertex carry the limit normal), and the centre pixel, the
// corner itself, within a level too.
TEST_F(Accuracy, TeapotDegenerateCornersShadeAsTheirLimitNormal) {
    // The corners in object space (size 1): x = -0.217 / 3.15, y = +-0.5, z = 0.
    const std::string x = "-0.0688888888888889";
    for (const bool top : {true, false}) {
        for (const char* shading : {"vertex", "fragment"}) {
            SCOPED_TRACE(std::string(top ? "knob " : "base ") + shading);
            const std::string eye_y = top ? "3" : "-3";
            const std::string at_y = top ? "0.5" : "-0.5";
            const std::string text =
                R"({"image": {"width": 48, "height": 48}, "shading": ")" + std::string(shading) +
                R"(", "camera": {"eye": [)" + x + ", " + eye_y + R"(, 0], "at": [)" + x + ", " +
                at_y +
                R"(, 0], "up": [0, 0, -1], "projection": "orthographic", "left": -0.04, "right": 0.04, "bottom": -0.04, "top": 0.04},
                "lights": [{"position": [0.6, )" +
                (top ? std::string("1") : std::string("-1")) +
                R"(, 0.3, 0], "specular": [1, 1, 1]}],
                "objects": [{"mesh": {"teapot": {"subdivisions": 32}},
                             "material": {"diffuse": [0.6, 0.5, 0.4], "specular": [0.4, 0.4, 0.4], "shininess": 10}}]})";
            auto scene = parse(text);
            EXPECT_EQ(non_finite_samples(scene), 0u);
            scene.image.background.a = 0;
            auto rendered =
                shared_renderer().render(scene, {.float_samples = true, .clamp_colour = true});
            ASSERT_TRUE(rendered.picture) << rendered.error;
            const auto cast = test::reference_raycast(scene, true);
            ASSERT_TRUE(std::holds_alternative<test::raycast_image>(cast));
            const auto& truth = std::get<test::raycast_image>(cast);
            const auto stats = test::measure_error(truth, rendered.picture->samples_float);
            if (std::getenv("HALFWAY_ACCURACY_VERBOSE") != nullptr) {
                std::printf("  %s %s: %s\n", top ? "knob top" : "base centre", shading,
                            stats.summary().c_str());
            }
            EXPECT_GT(stats.shaded_pixels, 2000u) << stats.summary();
            EXPECT_LE(stats.max_abs_levels, 1.0) << stats.summary();
            EXPECT_EQ(stats.coverage_mismatches, 0u) << stats.summary();
            // The pixel whose centre is half a pixel from the corner itself.
            const std::size_t at = truth.index(24, 24);
            ASSERT_TRUE(truth.covered[at]);
            for (int c = 0; c < 3; ++c) {
                EXPECT_NEAR(rendered.picture->samples_float[4 * at + std::size_t(c)],
                            truth.colour[at][c], 1.0 / 255)
                    << "channel " << c;
            }
        }
    }
}

// No predictor for an explicit mesh; a box shaded per fragment is exact.
TEST(PredictedShadingError, UnknownForAnExplicitMeshAndZeroForAFragmentShadedBox) {
    const auto mesh = test::parse_valid_scene(
        R"({"objects": [{"mesh": {"positions": [0, 0, 0, 1, 0, 0, 0, 1, 0], "triangles": [0, 1, 2]}}]})");
    EXPECT_EQ(renderer::describe(renderer::predict_shading_error(mesh)), "unknown");
    const auto box =
        test::parse_valid_scene(R"({"shading": "fragment", "objects": [{"mesh": {"box": {}}}]})");
    EXPECT_EQ(renderer::describe(renderer::predict_shading_error(box)), "max=0, rms=0");
    const auto gouraud_box =
        test::parse_valid_scene(R"({"shading": "vertex", "objects": [{"mesh": {"box": {}}}]})");
    EXPECT_EQ(renderer::describe(renderer::predict_shading_error(gouraud_box)), "unknown");
}

} // namespace
