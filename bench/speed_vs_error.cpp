// Speed against error: renders a sweep of scenes and measures each against the ray-cast ground
// truth (tests/support/reference_raycast.hpp), from float read-back so that quantization hides
// nothing. Driven by bench/speed_vs_error.py, which adds the daemon's end-to-end times and
// draws the plot (docs/accuracy.md).
//
//   build/bench/bench_speed_vs_error [--quick] [--repeats N] [--scenes DIR] > sweep.csv
//   build/bench/bench_speed_vs_error --teapot [--repeats N] > teapot.csv
//
// One CSV row per configuration: primitive, tessellation (slices x stacks), triangles,
// shading, model, samples, shininess, size, the median render time (render plus read-back,
// in the renderer, REPEATS runs, default 5), and the error statistics of image_error.hpp.
// With --scenes each configuration's scene is also written there as JSON (its id is the
// row's first column), for end-to-end timing through halfwayd.

#include "image_error.hpp"
#include "reference_raycast.hpp"

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/mesh_size.hpp>
#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/gl/scene_renderer.hpp>
#include <halfway/renderer/prediction/auto_tessellation.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <tuple>
#include <vector>

namespace {

namespace protocol = halfway::protocol;
namespace renderer = halfway::renderer;
namespace test = halfway::test;

struct configuration {
    // "default": protocol/default_scene.json (a red light whose sum saturates the red channel
    // near the highlight); "highlight": a white light and a material whose sum stays below 1
    // everywhere, so that the whole highlight shows in the error.
    std::string scene = "default";
    std::string primitive = "sphere"; // sphere, torus or teapot (slices = its subdivisions)
    std::uint32_t slices = 64;
    std::uint32_t stacks = 32;
    std::string shading = "vertex";
    std::string model = "blinn-phong";
    std::uint32_t samples = 1;
    double shininess = 100;
    std::uint32_t size = 512;
};

// The default scene (protocol/default_scene.json) or the highlight scene with the swept fields
// replaced; the torus is tilted towards the camera so that its hole and both sides of its tube
// are seen.
std::string scene_json(const configuration& c) {
    const bool highlight = c.scene == "highlight";
    const char* light =
        highlight
            ? R"("ambient": [0.1, 0.1, 0.1, 1], "diffuse": [1, 1, 1, 1], "specular": [1, 1, 1, 1])"
            : R"("ambient": [1, 0, 0, 1], "diffuse": [1, 0, 0, 1], "specular": [1, 0, 0, 1])";
    const char* material =
        highlight
            ? R"("ambient": [0.2, 0.2, 0.2, 1], "diffuse": [0.5, 0.4, 0.3, 1], "specular": [0.45, 0.45, 0.45, 1])"
            : R"("ambient": [0.2, 0.2, 0.2, 1], "diffuse": [1, 0.8, 0, 1], "specular": [1, 1, 1, 1])";
    char text[2048];
    const std::string mesh =
        c.primitive == "sphere"
            ? "{\"sphere\": {\"radius\": 1, \"slices\": " + std::to_string(c.slices) +
                  ", \"stacks\": " + std::to_string(c.stacks) + "}}"
        : c.primitive == "teapot"
            ? "{\"teapot\": {\"size\": 1.2, \"subdivisions\": " + std::to_string(c.slices) + "}}"
            : "{\"torus\": {\"major_radius\": 0.8, \"minor_radius\": 0.3, \"slices\": " +
                  std::to_string(c.slices) + ", \"stacks\": " + std::to_string(c.stacks) + "}}";
    // The torus tilted to show its hole, the teapot turned to show spout, handle and lid.
    const std::string transform =
        c.primitive == "sphere" ? "[]"
        : c.primitive == "teapot"
            ? R"([{"rotate": {"angle": 25, "axis": [1, 0, 0]}}, {"rotate": {"angle": -30, "axis": [0, 1, 0]}}])"
            : R"([{"rotate": {"angle": 60, "axis": [1, 0, 0]}}])";
    std::snprintf(text, sizeof text, R"({
  "image": {"width": %u, "height": %u, "background": [0, 0, 0, 1], "samples": %u},
  "camera": {"eye": [0, 0, 3], "at": [0, 0, 0], "up": [0, 1, 0],
             "projection": "perspective", "fovy": 45, "near": 0.1, "far": 100},
  "shading": "%s", "model": "%s",
  "lights": [{"position": [1, 2, 3, 1], %s}],
  "materials": {"gold": {%s, "shininess": %g}},
  "objects": [{"mesh": %s, "material": "gold", "transform": %s}]
})",
                  c.size, c.size, c.samples, c.shading.c_str(), c.model.c_str(), light, material,
                  c.shininess, mesh.c_str(), transform.c_str());
    return text;
}

double median(std::vector<double> values) {
    std::sort(values.begin(), values.end());
    return values[values.size() / 2];
}

// --teapot: Newell's teapot at 2 ... 64 subdivisions, both shading modes, on the highlight
// scene at 512^2.
std::vector<configuration> teapot_sweep() {
    std::vector<configuration> all;
    for (const char* shading : {"vertex", "fragment"}) {
        for (const std::uint32_t subdivisions : {2u, 4u, 8u, 16u, 32u, 64u}) {
            configuration c;
            c.primitive = "teapot";
            c.slices = c.stacks = subdivisions;
            c.shading = shading;
            c.scene = "highlight";
            c.shininess = 50;
            all.push_back(c);
        }
    }
    return all;
}

std::vector<configuration> sweep(bool quick) {
    std::vector<configuration> all;
    const std::vector<std::uint32_t> tessellations =
        quick ? std::vector<std::uint32_t>{8, 32, 128}
              : std::vector<std::uint32_t>{8, 16, 32, 64, 128, 256, 512, 1024};
    // The main grid: sphere tessellation x shading x shininess, both models, at 512^2, on the
    // scene whose highlight never saturates.
    for (const double shininess : {5.0, 50.0, 500.0}) {
        for (const char* model : {"blinn-phong", "phong"}) {
            for (const char* shading : {"vertex", "fragment"}) {
                for (const auto slices : tessellations) {
                    configuration c;
                    c.slices = slices;
                    c.stacks = std::max(2u, slices / 2);
                    c.shading = shading;
                    c.scene = "highlight";
                    c.model = model;
                    c.shininess = shininess;
                    all.push_back(c);
                }
            }
        }
    }
    // The default scene itself (shininess 100), with and without MSAA 4.
    for (const std::uint32_t samples : {1u, 4u}) {
        for (const char* shading : {"vertex", "fragment"}) {
            for (const auto slices : tessellations) {
                configuration c;
                c.slices = slices;
                c.stacks = std::max(2u, slices / 2);
                c.shading = shading;
                c.samples = samples;
                all.push_back(c);
            }
        }
    }
    // Image size, for the default scene's own tessellation and a fine one.
    for (const std::uint32_t size : {256u, 1024u, 2048u}) {
        if (quick && size > 1024) {
            continue;
        }
        for (const char* shading : {"vertex", "fragment"}) {
            for (const std::uint32_t slices : {64u, 256u}) {
                configuration c;
                c.slices = slices;
                c.stacks = slices / 2;
                c.shading = shading;
                c.size = size;
                all.push_back(c);
            }
        }
    }
    // Another primitive: the torus, on the highlight scene.
    for (const char* shading : {"vertex", "fragment"}) {
        for (const auto slices : tessellations) {
            if (slices > 512) {
                continue;
            }
            configuration c;
            c.scene = "highlight";
            c.primitive = "torus";
            c.slices = slices;
            c.stacks = std::max(3u, slices / 2);
            c.shading = shading;
            all.push_back(c);
        }
    }
    return all;
}

// A random scene for the auto-tessellation check: a sphere or a torus, one or two lights,
// either shading mode and model, shininess 1 to 200 (log-uniform), 256^2 to 1024^2.
std::string random_scene(std::mt19937& random, const std::string& tessellation) {
    std::uniform_real_distribution<double> unit(0, 1);
    const auto pick = [&](double low, double high) {
        return low + (high - low) * unit(random);
    };
    const bool torus = unit(random) < 0.3;
    const bool vertex = unit(random) < 0.5;
    const bool phong = unit(random) < 0.3;
    const std::uint32_t sizes[] = {256, 384, 512, 768, 1024};
    const std::uint32_t size = sizes[random() % 5];
    const double shininess = std::exp(pick(0, std::log(200.0)));
    std::string lights;
    const int count = unit(random) < 0.5 ? 1 : 2;
    for (int i = 0; i < count; ++i) {
        char light[256];
        const bool directional = unit(random) < 0.4;
        std::snprintf(light, sizeof light,
                      R"(%s{"position": [%.3f, %.3f, %.3f, %d], "diffuse": [%.3f, %.3f, %.3f],
                      "specular": [%.3f, %.3f, %.3f]})",
                      i ? ", " : "", pick(-3, 3), pick(-1, 3), pick(1, 4), directional ? 0 : 1,
                      pick(0.3, 1), pick(0.3, 1), pick(0.3, 1), pick(0.3, 1), pick(0.3, 1),
                      pick(0.3, 1));
        lights += light;
    }
    char text[2048];
    std::snprintf(text, sizeof text, R"({"image": {"width": %u, "height": %u},
        "camera": {"eye": [%.3f, %.3f, %.3f]}, "shading": "%s", "model": "%s",
        "lights": [%s],
        "objects": [{"mesh": {"%s": %s},
                     "material": {"diffuse": [%.3f, %.3f, %.3f], "specular": [%.3f, %.3f, %.3f],
                                  "shininess": %.3f},
                     "transform": [{"rotate": {"angle": %.1f, "axis": [%.3f, %.3f, %.3f]}},
                                   {"scale": [%.3f, %.3f, %.3f]}]}]})",
                  size, size, pick(-1.5, 1.5), pick(-1, 1.5), pick(2.6, 4),
                  vertex ? "vertex" : "fragment", phong ? "phong" : "blinn-phong", lights.c_str(),
                  torus ? "torus" : "sphere", tessellation.c_str(), pick(0.2, 0.7), pick(0.2, 0.7),
                  pick(0.2, 0.7), pick(0.1, 0.5), pick(0.1, 0.5), pick(0.1, 0.5), shininess,
                  pick(0, 180), pick(-1, 1), pick(-1, 1), pick(0.1, 1), 1.0, 1.0, 1.0);
    return text;
}

// The scene with its (first) object's "auto" replaced by slices x slices / 2.
protocol::scene with_fixed_tessellation(protocol::scene scene, std::uint32_t slices) {
    std::visit(
        [&](auto& shape) {
            using shape_type = std::decay_t<decltype(shape)>;
            if constexpr (std::is_same_v<shape_type, protocol::sphere> ||
                          std::is_same_v<shape_type, protocol::torus>) {
                shape.slices = slices;
                shape.stacks = slices / 2;
            }
        },
        scene.objects.front().shape);
    return scene;
}

// --validate-auto N: N random scenes with "auto" and max_error 1. Prints one CSV row per
// scene (the choice, its achieved max error against the truth and its render time; the
// smallest fixed tessellation of a ladder that meets the budget on that scene), then a summary:
// the fraction within budget, and the cost of auto against the one fixed tessellation that
// meets the budget on every scene.
int validate_auto(renderer::scene_renderer& scene_renderer, int count, int repeats) {
    std::mt19937 random(20261212);
    const std::uint32_t ladder[] = {16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512, 768, 1024};
    std::printf("scene,primitive,shading,model,shininess,size,auto_slices,auto_stacks,predicted,"
                "capped,achieved_max,auto_ms,smallest_fixed_slices\n");
    struct row {
        std::string text; // the scene as generated, "auto" included
        double auto_ms = 0;
        bool within = false;
        bool capped = false;
        std::uint32_t needed = 0; // 0: no ladder value meets the budget
    };
    std::vector<row> rows;
    const auto render_ms = [&](const protocol::scene& scene) {
        std::vector<double> times;
        for (int r = 0; r < repeats; ++r) {
            auto timed = scene_renderer.render(scene);
            times.push_back(timed.timings.render_ms + timed.timings.readback_ms);
        }
        return median(times);
    };
    const auto achieved = [&](protocol::scene scene, const test::raycast_image& truth) {
        scene.image.background.a = 0;
        auto measured = scene_renderer.render(scene, {.float_samples = true, .clamp_colour = true});
        return test::measure_error(truth, measured.picture->samples_float).p999_levels;
    };
    for (int i = 0; i < count; ++i) {
        const std::string text = random_scene(random, R"({"slices": "auto", "stacks": "auto"})");
        auto parsed = protocol::parse_scene(text);
        if (!parsed.value) {
            std::fprintf(stderr, "bad random scene:\n%s\n", text.c_str());
            return 1;
        }
        protocol::scene scene = *parsed.value;
        const auto truth_variant = test::reference_raycast(scene, true);
        const auto& truth = std::get<test::raycast_image>(truth_variant);
        const auto choices = renderer::resolve_auto_tessellation(scene);
        row r;
        r.capped = !choices.front().meets_budget;
        const double max_error = achieved(scene, truth);
        r.within = max_error <= 1.0;
        r.auto_ms = render_ms(scene);
        // The same scene drawn with each fixed tessellation (stacks = slices / 2) up the ladder.
        for (const auto slices : ladder) {
            const protocol::scene fixed = with_fixed_tessellation(*parsed.value, slices);
            if (achieved(fixed, truth) <= 1.0) {
                r.needed = slices;
                break;
            }
        }
        const auto& c = choices.front();
        std::printf("%d,%s,%s,%s,%g,%u,%u,%u,%.4f,%d,%.4f,%.4f,%u\n", i,
                    std::holds_alternative<protocol::torus>(scene.objects[0].shape) ? "torus"
                                                                                    : "sphere",
                    scene.shading == protocol::shading_mode::vertex ? "vertex" : "fragment",
                    scene.model == protocol::lighting_model::phong ? "phong" : "blinn-phong",
                    scene.objects[0].surface.shininess, scene.image.width, c.slices, c.stacks,
                    c.predicted_max_error, r.capped ? 1 : 0, max_error, r.auto_ms, r.needed);
        std::fflush(stdout);
        r.text = text;
        rows.push_back(r);
    }
    // The one fixed tessellation that meets the budget everywhere (the largest needed; the
    // ladder's top where some scene needs more), and what it costs on every scene.
    std::uint32_t everywhere = 0;
    bool reachable = true;
    for (const auto& r : rows) {
        everywhere = std::max(everywhere, r.needed);
        reachable = reachable && r.needed != 0;
    }
    if (!reachable) {
        everywhere = ladder[std::size(ladder) - 1];
    }
    double auto_total = 0;
    double fixed_total = 0;
    std::size_t within = 0;
    std::size_t uncapped = 0;
    std::size_t uncapped_within = 0;
    for (const auto& r : rows) {
        auto parsed = protocol::parse_scene(r.text);
        const protocol::scene fixed = with_fixed_tessellation(*parsed.value, everywhere);
        fixed_total += render_ms(fixed);
        auto_total += r.auto_ms;
        within += r.within ? 1 : 0;
        uncapped += r.capped ? 0 : 1;
        uncapped_within += !r.capped && r.within ? 1 : 0;
    }
    std::fprintf(stderr,
                 "auto within 1 level: %zu of %zu scenes (%.1f%%); of the %zu the predictor did "
                 "not cap: %zu (%.1f%%)\n"
                 "fixed tessellation meeting the budget on every scene: %ux%u%s\n"
                 "render time, all scenes: auto %.1f ms, fixed %.1f ms (auto / fixed = %.3f)\n",
                 within, rows.size(), 100.0 * double(within) / double(rows.size()), uncapped,
                 uncapped_within,
                 100.0 * double(uncapped_within) / double(std::max<std::size_t>(uncapped, 1)),
                 everywhere, everywhere / 2,
                 reachable ? "" : " (the ladder's top: some scene needs more)", auto_total,
                 fixed_total, auto_total / fixed_total);
    return 0;
}

} // namespace

int main(int argc, char** argv) {
    bool quick = false;
    bool teapot = false;
    int repeats = 5;
    std::string scenes_dir;
    int validate = 0;
    for (int i = 1; i < argc; ++i) {
        const std::string arg = argv[i];
        if (arg == "--quick") {
            quick = true;
        } else if (arg == "--teapot") {
            teapot = true;
        } else if (arg == "--repeats" && i + 1 < argc) {
            repeats = std::max(1, std::atoi(argv[++i]));
        } else if (arg == "--scenes" && i + 1 < argc) {
            scenes_dir = argv[++i];
        } else if (arg == "--validate-auto" && i + 1 < argc) {
            validate = std::max(1, std::atoi(argv[++i]));
        } else {
            std::fprintf(stderr,
                         "usage: %s [--quick | --teapot] [--repeats N] [--scenes DIR] "
                         "[--validate-auto N]\n",
                         argv[0]);
            return 2;
        }
    }
    renderer::scene_renderer scene_renderer(renderer::gl_context::create({}));
    std::fprintf(stderr, "renderer: %s\n", scene_renderer.info().gl_renderer.c_str());
    if (validate > 0) {
        return validate_auto(scene_renderer, validate, repeats);
    }
    std::printf(
        "id,scene,primitive,slices,stacks,triangles,shading,model,samples,shininess,size,"
        "render_ms,shaded_pixels,rmse_levels,max_abs_levels,psnr_db,fraction_over_1,"
        "fraction_over_4,silhouette_pixels,coverage_mismatches,non_finite,predicted_max_levels\n");
    // The truth depends on neither tessellation, shading nor samples: one per the rest.
    std::map<std::tuple<std::string, std::string, double, std::uint32_t>, test::raycast_image>
        truths;
    int id = 0;
    for (const auto& c : teapot ? teapot_sweep() : sweep(quick)) {
        const std::string text = scene_json(c);
        auto parsed = protocol::parse_scene(text);
        if (!parsed.value) {
            std::fprintf(stderr, "bad sweep scene:\n%s\n", text.c_str());
            return 1;
        }
        if (!scenes_dir.empty()) {
            std::ofstream(scenes_dir + "/" + std::to_string(id) + ".json") << text;
        }
        protocol::scene scene = *parsed.value;
        const auto key = std::tuple{c.scene + "/" + c.primitive, c.model, c.shininess, c.size};
        if (truths.count(key) == 0) {
            auto truth = test::reference_raycast(scene, true);
            if (const auto* error = std::get_if<std::string>(&truth)) {
                std::fprintf(stderr, "ray cast: %s\n", error->c_str());
                return 1;
            }
            truths.emplace(key, std::get<test::raycast_image>(std::move(truth)));
        }
        // Timed as the product renders it (8-bit read-back); measured from a float read-back
        // of the same clamped colours over a transparent background, whose alpha is coverage.
        std::vector<double> times;
        for (int r = 0; r < repeats; ++r) {
            auto timed = scene_renderer.render(scene);
            if (!timed.picture) {
                std::fprintf(stderr, "render: %s\n", timed.error.c_str());
                return 1;
            }
            times.push_back(timed.timings.render_ms + timed.timings.readback_ms);
        }
        scene.image.background.a = 0;
        auto measured = scene_renderer.render(scene, {.float_samples = true, .clamp_colour = true});
        if (!measured.picture || measured.picture->channels != 4) {
            std::fprintf(stderr, "float render: %s\n", measured.error.c_str());
            return 1;
        }
        const auto stats = test::measure_error(truths.at(key), measured.picture->samples_float);
        const auto size = protocol::drawn_size(scene.objects.front().shape);
        // What the auto-tessellation predictor expects of this configuration.
        const double predicted = renderer::predict_max_error(scene, 0, c.slices, c.stacks);
        std::printf(
            "%d,%s,%s,%u,%u,%llu,%s,%s,%u,%g,%u,%.4f,%zu,%.5f,%.5f,%.3f,%.6f,%.6f,%zu,%zu,%zu,"
            "%.5f\n",
            id, c.scene.c_str(), c.primitive.c_str(), c.slices, c.stacks,
            static_cast<unsigned long long>(size ? size->triangles : 0), c.shading.c_str(),
            c.model.c_str(), c.samples, c.shininess, c.size, median(times), stats.shaded_pixels,
            stats.rmse_levels, stats.max_abs_levels, stats.psnr_db, stats.fraction_over_1,
            stats.fraction_over_4, stats.silhouette_pixels, stats.coverage_mismatches,
            stats.non_finite_samples, predicted);
        std::fflush(stdout);
        ++id;
    }
    return 0;
}
