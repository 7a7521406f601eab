// The render cost model (renderer/prediction/render_cost.hpp): the estimate follows every feature
// the renderer's work grows with, stays finite on any scene, refuses the tiny scenes that buy
// seconds of a worker under the default limits, and admits the default and standard scenes.
// No GL and no timing: the coefficients are bench/cost_fit.cpp's.

#include "standard_scenes.hpp"

#include <halfway/protocol/limits.hpp>
#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/prediction/render_cost.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>
#include <string>

namespace halfway {
namespace {

using renderer::image_format;

protocol::scene parse(const std::string& text) {
    auto parsed = protocol::parse_scene(text);
    if (!parsed.value) {
        ADD_FAILURE() << protocol::problem_document(parsed.faults).dump() << " for " << text;
        return {};
    }
    return *parsed.value;
}

protocol::scene default_scene() {
    return parse(std::string(protocol::default_scene_json()));
}

double estimate(const protocol::scene& scene, image_format format = image_format::png) {
    return renderer::estimate_render_ms(scene, format);
}

std::string lights_json(int count) {
    std::string out;
    for (int i = 0; i < count; ++i) {
        out += i ? R"(, {"position": [1, 1, 1, 0]})" : R"({"position": [1, 1, 1, 0]})";
    }
    return out;
}

// A sphere under `lights` default lights, everything else at its default.
protocol::scene sphere_scene(int size, int samples, const char* shading, int lights, int slices,
                             int stacks) {
    return parse(R"({"image": {"width": )" + std::to_string(size) + R"(, "height": )" +
                 std::to_string(size) + R"(, "samples": )" + std::to_string(samples) +
                 R"(}, "shading": ")" + shading + R"(", "lights": [)" + lights_json(lights) +
                 R"(], "objects": [{"mesh": {"sphere": {"slices": )" + std::to_string(slices) +
                 R"(, "stacks": )" + std::to_string(stacks) + "}}}]}");
}

TEST(RenderCost, GrowsWithImageSize) {
    double previous = 0;
    for (int size : {64, 256, 1024, 4096}) {
        const double cost = estimate(sphere_scene(size, 1, "vertex", 1, 64, 32));
        EXPECT_GT(cost, previous) << size;
        previous = cost;
    }
}

TEST(RenderCost, GrowsWithSamples) {
    const auto at = [](int samples) {
        return estimate(sphere_scene(1024, samples, "vertex", 1, 64, 32));
    };
    EXPECT_GT(at(2), at(1));
    // llvmpipe's MSAA costs the same per pixel at 2 and 4 samples (bench/cost_fit.cpp).
    EXPECT_GE(at(4), at(2));
    // 8 is 4 samples in each of 2 columns, read back as float.
    EXPECT_GT(at(8), 1.5 * at(4));
}

TEST(RenderCost, GrowsWithTriangles) {
    double previous = 0;
    for (int slices : {16, 128, 512, 1024}) {
        const double cost = estimate(sphere_scene(512, 1, "vertex", 1, slices, slices / 2));
        EXPECT_GT(cost, previous) << slices;
        previous = cost;
    }
}

TEST(RenderCost, GrowsWithLightsInBothShadingModes) {
    for (const char* shading : {"vertex", "fragment"}) {
        double previous = 0;
        for (int lights : {0, 1, 4, 16}) {
            const double cost = estimate(sphere_scene(1024, 1, shading, lights, 256, 128));
            EXPECT_GT(cost, previous) << shading << " " << lights;
            previous = cost;
        }
    }
}

TEST(RenderCost, PerVertexLightingGrowsWithVerticesTimesLights) {
    // Each light adds more to a fine mesh than to a coarse one.
    const auto added_by_15_lights = [](int slices) {
        return estimate(sphere_scene(512, 1, "vertex", 16, slices, slices / 2)) -
               estimate(sphere_scene(512, 1, "vertex", 1, slices, slices / 2));
    };
    EXPECT_GT(added_by_15_lights(1024), 10 * added_by_15_lights(64));
}

TEST(RenderCost, FragmentShadingCostsMoreThanVertexShadingAtLargeImages) {
    EXPECT_GT(estimate(sphere_scene(2048, 1, "fragment", 4, 64, 32)),
              estimate(sphere_scene(2048, 1, "vertex", 4, 64, 32)));
}

TEST(RenderCost, GrowsWithObjects) {
    std::string objects;
    double previous = 0;
    for (int count = 1; count <= 64; count *= 4) {
        objects.clear();
        for (int i = 0; i < count; ++i) {
            objects += std::string(i ? ", " : "") + R"({"mesh": {"box": {}}})";
        }
        const double cost = estimate(parse(R"({"objects": [)" + objects + "]}"));
        EXPECT_GT(cost, previous) << count;
        previous = cost;
    }
}

TEST(RenderCost, SlowerCompressionAndFloatOutputCostMore) {
    const auto with_preset = [](const char* preset) {
        auto scene = default_scene();
        scene.output.compression =
            preset == std::string("small")      ? protocol::compression_preset::small
            : preset == std::string("balanced") ? protocol::compression_preset::balanced
                                                : protocol::compression_preset::fast;
        return scene;
    };
    EXPECT_LT(estimate(with_preset("fast")), estimate(with_preset("balanced")));
    EXPECT_LT(estimate(with_preset("balanced")), estimate(with_preset("small")));
    // EXR reads the framebuffer back as float and writes half floats.
    EXPECT_LT(estimate(with_preset("fast")), estimate(with_preset("fast"), image_format::exr));
    EXPECT_GT(estimate(with_preset("fast"), image_format::tiff), 0);
}

TEST(RenderCost, TranslucencyCostsMore) {
    auto translucent = default_scene();
    translucent.objects.front().surface.diffuse.a = 0.5;
    EXPECT_GT(estimate(translucent), estimate(default_scene()));
}

TEST(RenderCost, AutoTessellationCostsItsWorstCase) {
    // The renderer chooses at most the cap the limits were checked against: 1024 x 512.
    const auto automatic =
        parse(R"({"objects": [{"mesh": {"sphere": {"slices": "auto", "stacks": "auto"}}}]})");
    const auto cap =
        parse(R"({"objects": [{"mesh": {"sphere": {"slices": 1024, "stacks": 512}}}]})");
    EXPECT_DOUBLE_EQ(estimate(automatic), estimate(cap));
    EXPECT_GT(estimate(automatic), estimate(default_scene()));
}

TEST(RenderCost, FiniteAndNonNegativeAtTheLimits) {
    const protocol::limits limits;
    // Every limit at once, as far as they allow together: the widest image at its pixel and
    // sample limits, every light, per-fragment shading, the triangle limit in 4 "auto" spheres.
    const std::string widest =
        R"({"image": {"width": )" + std::to_string(limits.max_width) + R"(, "height": )" +
        std::to_string(limits.max_pixels / limits.max_width) +
        R"(, "samples": 2, "background": [0, 0, 0, 0.5]}, "shading": "fragment", "lights": [)" +
        lights_json(int(limits.max_lights)) + R"(], "objects": [)";
    std::string objects;
    for (int i = 0; i < 4; ++i) {
        objects += std::string(i ? ", " : "") +
                   R"({"mesh": {"sphere": {"slices": "auto", "stacks": "auto"}}})";
    }
    for (image_format format : {image_format::png, image_format::exr, image_format::tiff}) {
        const double cost = estimate(parse(widest + objects + "]}"), format);
        EXPECT_TRUE(std::isfinite(cost));
        EXPECT_GT(cost, renderer::default_max_render_cost_ms);
    }
    // An empty scene still clears, reads back and encodes.
    const double empty = estimate(parse(R"({"objects": []})"));
    EXPECT_TRUE(std::isfinite(empty));
    EXPECT_GT(empty, 0);
}

TEST(RenderCost, FiniteForCountsNoParsedSceneHas) {
    // Not a scene parse_scene accepts, but the estimate must not wrap or turn NaN on one.
    protocol::scene scene;
    scene.image.width = std::numeric_limits<std::uint32_t>::max();
    scene.image.height = std::numeric_limits<std::uint32_t>::max();
    scene.image.samples = std::numeric_limits<std::uint32_t>::max();
    scene.shading = protocol::shading_mode::fragment;
    scene.lights.resize(64);
    protocol::sphere huge;
    huge.slices = std::numeric_limits<std::uint32_t>::max();
    huge.stacks = std::numeric_limits<std::uint32_t>::max();
    scene.objects.push_back({huge, {}, glm::dmat4(1.0)});
    for (image_format format : {image_format::png, image_format::exr, image_format::tiff}) {
        const double cost = estimate(scene, format);
        EXPECT_TRUE(std::isfinite(cost));
        EXPECT_GT(cost, 1e9);
    }
}

// Today's default limits let a scene of a couple of hundred bytes ask for seconds of a worker:
// the largest square image the sample limit allows with 2 samples, shaded per fragment, and the
// largest sphere max_tessellation allows (bench/cost_fit.cpp measures the 16-light one).
TEST(RenderCost, RefusesTheTinyScenesThatBuySeconds) {
    const std::string head =
        R"({"image":{"width":4096,"height":4096,"samples":2},"shading":"fragment","lights":[)";
    const std::string tail = R"(],"objects":[{"mesh":{"sphere":{"slices":1024,"stacks":1024}}}]})";
    const std::string tiny = head + R"({"position":[1,1,1,0]})" + tail;
    EXPECT_LT(tiny.size(), 200u);
    EXPECT_GT(estimate(parse(tiny)), renderer::default_max_render_cost_ms);
    // Measured at 22 s of CPU (docs/performance.md); the model says more than 4x the limit.
    const std::string every_light = head + lights_json(16) + tail;
    EXPECT_LT(every_light.size(), 600u); // 512 bytes without the spaces
    EXPECT_GT(estimate(parse(every_light)), 4 * renderer::default_max_render_cost_ms);
}

TEST(RenderCost, AdmitsTheDefaultAndStandardScenes) {
    const double quarter = renderer::default_max_render_cost_ms / 4;
    EXPECT_LT(estimate(default_scene()), quarter);
    for (const char* name : {"s1", "s2", "s3", "s4"}) {
        const auto scene = parse(bench::standard_scene(name).request(0));
        for (image_format format : {image_format::png, image_format::exr, image_format::tiff}) {
            EXPECT_LT(estimate(scene, format), quarter) << name;
        }
    }
}

TEST(RenderCost, JsonListsEveryTermWithItsCoefficient) {
    const renderer::render_cost_model model;
    const nlohmann::json described = renderer::to_json(model);
    EXPECT_EQ(described.at("unit"), "milliseconds of one worker");
    EXPECT_EQ(described.at("msaa_samples"), model.msaa_samples);
    const auto terms = renderer::render_cost_terms();
    ASSERT_EQ(described.at("terms").size(), terms.size());
    for (std::size_t i = 0; i < terms.size(); ++i) {
        const auto& term = described.at("terms").at(i);
        EXPECT_EQ(term.at("name"), std::string(terms[i].name));
        EXPECT_EQ(term.at("coefficient_ms").get<double>(), model.*terms[i].coefficient);
        EXPECT_FALSE(term.at("per").get<std::string>().empty());
    }
}

TEST(RenderCost, EstimateIsTheSumOfItsTerms) {
    // A model with one coefficient set prices exactly that feature.
    const auto scene = sphere_scene(1000, 4, "fragment", 3, 64, 32);
    for (const auto& term : renderer::render_cost_terms()) {
        renderer::render_cost_model only;
        for (const auto& other : renderer::render_cost_terms()) {
            only.*other.coefficient = 0;
        }
        only.*term.coefficient = 1;
        const auto features = renderer::cost_features(scene, image_format::png);
        EXPECT_DOUBLE_EQ(renderer::estimate_render_ms(scene, image_format::png, only),
                         features.*term.feature)
            << term.name;
    }
    const auto features = renderer::cost_features(scene, image_format::png);
    EXPECT_DOUBLE_EQ(features.megapixels, 1.0);
    EXPECT_DOUBLE_EQ(features.mega_msaa_pixels, 1.0);
    EXPECT_DOUBLE_EQ(features.framebuffer_megabytes, 8.0); // RGB8 (as 4 bytes) and depth
    EXPECT_DOUBLE_EQ(features.mega_fragment_lights, 3.0);
    EXPECT_DOUBLE_EQ(features.mega_triangles, 2.0 * 64 * 31 / 1e6);
    EXPECT_DOUBLE_EQ(features.mega_vertex_lights, 0.0); // lit per fragment
}

} // namespace
} // namespace halfway
