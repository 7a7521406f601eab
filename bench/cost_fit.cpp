// Issue 11: fits the render cost model (renderer/prediction/render_cost.hpp) to this renderer.
// Renders a designed set of scenes that moves one feature at a time away from the default scene
// (image size 64 ... 8192, samples 1 ... 8, triangles up to 2M, 1 ... 1024 objects, explicit meshes
// smooth and flat, 0 ... 16 lights, vertex and fragment shading, both lighting models, every
// format and preset, translucency) plus a few scenes that push several at once and the
// standard scenes S1-S4, times render + read-back + encode on one renderer, fits the model's
// coefficients by non-negative least squares on relative error, and prints each scene's
// measured and predicted cost, the error summary (in-sample and leave-one-out) and the
// coefficients as render_cost.cpp's initializer.
//
//   build/bench/bench_cost_fit [RUNS]        (default 3)
//
// One renderer is one halfwayd worker: LP_NUM_THREADS is set to 2 unless already set, what
// halfwayd gives each of its two default workers on this 2-core machine (docs/performance.md).
// The geometry cache is off, so every render builds and uploads its meshes as a request with a
// new mesh does, and before each timed run a 16 x 16 render of the scene's shader variant
// compiles the program (the first time) and makes the timed render allocate its framebuffer
// again, as a request whose image differs from its worker's last one does.
//
// What is timed is the process's CPU time (the renderer's thread and llvmpipe's rasteriser
// threads). It is what a render takes from the machine, and on this 2-core machine with both
// default workers busy it is also about the wall time a worker spends on it, which is when a
// limit on cost matters. It is also the figure that holds still on a shared machine: wall time
// is printed beside it, and is up to 2x lower on an idle machine (the rasterisers run on both
// cores) and several times higher while others build.
//
// Why relative error: the costs span four orders of magnitude (1 ms ... tens of seconds);
// absolute least squares would fit the few largest scenes and ignore the rest, while relative
// error weighs scenes alike and keeps the problem linear in the coefficients (a log-space fit
// would not be, since the model is a sum of terms). Relative to at least 100 ms, though
// (relative_from_ms): the model exists to draw a line near 2 s. Non-negative: every term is
// work the renderer does, and a negative coefficient would let one feature cancel another's
// cost in scenes outside the design. The least of the runs, not their median: on a shared
// machine the noise only ever adds (others' processes take caches and memory bandwidth even
// from CPU time), so the least is the closest to the cost itself.

#include "standard_scenes.hpp"

#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/encoding/encode.hpp>
#include <halfway/renderer/gl/scene_renderer.hpp>
#include <halfway/renderer/prediction/render_cost.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <time.h>
#include <vector>

namespace {

namespace bench = halfway::bench;
namespace protocol = halfway::protocol;
namespace renderer = halfway::renderer;

using clock_type = std::chrono::steady_clock;

double ms_since(clock_type::time_point start) {
    return std::chrono::duration<double, std::milli>(clock_type::now() - start).count();
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

// One designed scene: the default scene's camera, sphere and material, with one or more
// features moved.
struct spec {
    std::string name;
    int width = 512;
    int height = 512;
    int samples = 1;
    const char* shading = "vertex";
    const char* model = "blinn-phong";
    int lights = 1;
    enum class shape { sphere, spheres, boxes, grid_mesh, none } objects = shape::sphere;
    int slices = 64; // sphere: slices x slices / 2; spheres: each
    int stacks = 0;  // 0: slices / 2
    int count = 1;   // spheres, boxes
    int grid = 0;    // grid_mesh: vertices per side
    bool flat = false;
    double alpha = 1;
    renderer::image_format format = renderer::image_format::png;
    const char* compression = "fast";
    std::string text{}; // a standard scene's text: everything above is then ignored
};

// The i-th light of a scene: point, directional, spot and attenuated in turn, spread around
// the front of the object so that each lights part of it.
std::string light_json(int i) {
    const double angle = 0.7 * i;
    const double x = 2 * std::cos(angle);
    const double y = 1.5 + std::sin(angle);
    char text[320];
    switch (i % 4) {
    case 0:
        std::snprintf(text, sizeof text,
                      R"({"position": [%.3f, %.3f, 3, 1], "diffuse": [0.5, 0.4, 0.3]})", x, y);
        break;
    case 1:
        std::snprintf(text, sizeof text,
                      R"({"position": [%.3f, %.3f, 2, 0], "diffuse": [0.2, 0.3, 0.5]})", x, y);
        break;
    case 2:
        std::snprintf(
            text, sizeof text,
            R"({"position": [%.3f, %.3f, 4, 1], "spot": {"direction": [%.3f, %.3f, -4], "cutoff": 40, "exponent": 2}})",
            x, y, -x, -y);
        break;
    default:
        std::snprintf(text, sizeof text,
                      R"({"position": [%.3f, %.3f, 3, 1], "attenuation": [1, 0.1, 0.02]})", x, y);
        break;
    }
    return text;
}

// k x k copies of `mesh` over the square the default sphere covers, each scaled to its cell.
std::string object_grid(const std::string& mesh, const std::string& material, int count) {
    const int k = int(std::ceil(std::sqrt(double(count))));
    std::string out;
    for (int i = 0; i < count; ++i) {
        const double cell = 2.0 / k;
        const double x = -1 + cell * (i % k + 0.5);
        const double y = -1 + cell * (i / k + 0.5);
        char object[512];
        std::snprintf(
            object, sizeof object,
            R"(%s{"mesh": %s, "transform": [{"translate": [%.4f, %.4f, 0]}, {"rotate": {"angle": %d, "axis": [1, 1, 0]}}, {"scale": [%.4f, %.4f, %.4f]}], "material": %s})",
            i ? ", " : "", mesh.c_str(), x, y, (i * 37) % 360, cell * 0.45, cell * 0.45,
            cell * 0.45, material.c_str());
        out += object;
    }
    return out;
}

// A rippled n x n grid of vertices, 2 (n - 1)^2 triangles, as bench S3 is, built in memory
// rather than parsed (parsing is not what the model predicts).
protocol::explicit_mesh grid_mesh(int n, bool flat) {
    protocol::explicit_mesh mesh;
    mesh.positions.reserve(std::size_t(n) * n * 3);
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            const double x = -1 + 2.0 * j / (n - 1);
            const double y = -1 + 2.0 * i / (n - 1);
            mesh.positions.insert(mesh.positions.end(),
                                  {x, y, 0.05 * std::sin(12 * x) * std::cos(12 * y)});
        }
    }
    for (int i = 0; i + 1 < n; ++i) {
        for (int j = 0; j + 1 < n; ++j) {
            const auto a = std::uint32_t(i * n + j);
            const auto b = a + 1;
            const auto c = a + std::uint32_t(n);
            const auto d = c + 1;
            mesh.indices.insert(mesh.indices.end(), {a, b, d, a, d, c});
            mesh.face_sizes.insert(mesh.face_sizes.end(), {3u, 3u});
        }
    }
    mesh.mode = flat ? protocol::normals_mode::flat : protocol::normals_mode::smooth;
    return mesh;
}

std::string scene_text(const spec& s) {
    if (!s.text.empty()) {
        return s.text;
    }
    std::string lights;
    for (int i = 0; i < s.lights; ++i) {
        lights += (i ? ", " : "") + light_json(i);
    }
    char material[192];
    std::snprintf(material, sizeof material,
                  R"({"diffuse": [1, 0.8, 0, %.2f], "specular": [1, 1, 1], "shininess": 50})",
                  s.alpha);
    std::string objects;
    const int stacks = s.stacks ? s.stacks : std::max(2, s.slices / 2);
    char sphere[128];
    std::snprintf(sphere, sizeof sphere, R"({"sphere": {"slices": %d, "stacks": %d}})", s.slices,
                  stacks);
    switch (s.objects) {
    case spec::shape::sphere:
        objects = std::string(R"({"mesh": )") + sphere + R"(, "material": )" + material + "}";
        break;
    case spec::shape::spheres:
        objects = object_grid(sphere, material, s.count);
        break;
    case spec::shape::boxes:
        objects = object_grid(R"({"box": {}})", material, s.count);
        break;
    case spec::shape::grid_mesh: // the box is replaced by the mesh after parsing
        objects = std::string(R"({"mesh": {"box": {}}, "material": )") + material + "}";
        break;
    case spec::shape::none:
        break;
    }
    char head[256];
    std::snprintf(
        head, sizeof head,
        R"({"image": {"width": %d, "height": %d, "samples": %d}, "shading": "%s", "model": "%s", "output": {"compression": "%s"},)",
        s.width, s.height, s.samples, s.shading, s.model, s.compression);
    return std::string(head) + R"( "lights": [)" + lights + R"(], "objects": [)" + objects + "]}";
}

std::optional<protocol::scene> make_scene(const spec& s) {
    auto parsed = protocol::parse_scene(scene_text(s));
    if (!parsed.value) {
        std::fprintf(stderr, "bench_cost_fit: %s does not parse: %s\n", s.name.c_str(),
                     protocol::problem_document(parsed.faults).dump().c_str());
        return std::nullopt;
    }
    if (s.objects == spec::shape::grid_mesh) {
        parsed.value->objects.front().shape = grid_mesh(s.grid, s.flat);
        parsed.value->view.eye = {0, -1.5, 2.5};
    }
    return std::move(parsed.value);
}

std::vector<spec> design() {
    using shape = spec::shape;
    using format = renderer::image_format;
    std::vector<spec> d;
    const auto add = [&](spec s) {
        d.push_back(std::move(s));
    };
    // Pixels.
    for (int size : {64, 128, 256, 512, 1024, 2048, 4096}) {
        add({.name = "size " + std::to_string(size), .width = size, .height = size});
    }
    add({.name = "size 8192x1024", .width = 8192, .height = 1024});
    // Samples: 8 is 4 MSAA samples in each of 2 columns on llvmpipe.
    for (int size : {1024, 2048}) {
        for (int samples : {2, 4, 8}) {
            add({.name = "size " + std::to_string(size) + " samples " + std::to_string(samples),
                 .width = size,
                 .height = size,
                 .samples = samples});
        }
    }
    add({.name = "size 256 samples 8", .width = 256, .height = 256, .samples = 8});
    add({.name = "size 4096 samples 2", .width = 4096, .height = 4096, .samples = 2});
    // Triangles.
    for (int slices : {128, 256, 512, 1024}) {
        add({.name = "sphere " + std::to_string(slices) + "x" + std::to_string(slices / 2),
             .width = 256,
             .height = 256,
             .slices = slices});
    }
    add({.name = "sphere 1024x1024 (2M triangles)",
         .width = 256,
         .height = 256,
         .slices = 1024,
         .stacks = 1024});
    // Objects.
    add({.name = "16 spheres 32x16", .objects = shape::spheres, .slices = 32, .count = 16});
    add({.name = "256 spheres 16x8", .objects = shape::spheres, .slices = 16, .count = 256});
    add({.name = "1024 boxes", .objects = shape::boxes, .count = 1024});
    add({.name = "64 spheres 128x64 (1M triangles)",
         .objects = shape::spheres,
         .slices = 128,
         .count = 64});
    // Explicit meshes.
    add({.name = "mesh 200k smooth", .objects = shape::grid_mesh, .grid = 317});
    add({.name = "mesh 1M smooth", .objects = shape::grid_mesh, .grid = 708});
    add({.name = "mesh 200k flat", .objects = shape::grid_mesh, .grid = 317, .flat = true});
    add({.name = "mesh 665k flat (2M vertices)",
         .objects = shape::grid_mesh,
         .grid = 577,
         .flat = true});
    // Lights, per-vertex shading.
    for (int lights : {0, 4, 8, 16}) {
        add({.name = "vertex, sphere 256x128, " + std::to_string(lights) + " lights",
             .lights = lights,
             .slices = 256});
    }
    for (int lights : {4, 16}) {
        add({.name = "vertex, sphere 1024x512, " + std::to_string(lights) + " lights",
             .lights = lights,
             .slices = 1024});
    }
    // Per-fragment shading.
    for (int size : {512, 1024, 2048}) {
        for (int lights : {0, 1, 4, 16}) {
            add({.name =
                     "fragment " + std::to_string(size) + ", " + std::to_string(lights) + " lights",
                 .width = size,
                 .height = size,
                 .shading = "fragment",
                 .lights = lights});
        }
    }
    for (int samples : {2, 4}) {
        add({.name = "fragment 1024 samples " + std::to_string(samples) + ", 4 lights",
             .width = 1024,
             .height = 1024,
             .samples = samples,
             .shading = "fragment",
             .lights = 4});
    }
    add({.name = "fragment 1024 samples 8, 8 lights",
         .width = 1024,
         .height = 1024,
         .samples = 8,
         .shading = "fragment",
         .lights = 8});
    // Per-fragment shading of small triangles.
    add({.name = "fragment 512, 4 lights, sphere 512x256",
         .shading = "fragment",
         .lights = 4,
         .slices = 512});
    add({.name = "fragment 1024, 16 lights, sphere 1024x512",
         .width = 1024,
         .height = 1024,
         .shading = "fragment",
         .lights = 16,
         .slices = 1024});
    add({.name = "fragment 2048 samples 4, 8 lights, sphere 1024x1024",
         .width = 2048,
         .height = 2048,
         .samples = 4,
         .shading = "fragment",
         .lights = 8,
         .slices = 1024,
         .stacks = 1024});
    add({.name = "fragment 4096, 4 lights",
         .width = 4096,
         .height = 4096,
         .shading = "fragment",
         .lights = 4});
    // The Phong model.
    add({.name = "fragment 1024, 4 lights, phong",
         .width = 1024,
         .height = 1024,
         .shading = "fragment",
         .model = "phong",
         .lights = 4});
    add({.name = "vertex, sphere 1024x512, 8 lights, phong",
         .model = "phong",
         .lights = 8,
         .slices = 1024});
    // Formats and presets.
    struct encoding {
        const char* name;
        format f;
        const char* compression;
    };
    for (const encoding& e :
         {encoding{"png balanced", format::png, "balanced"},
          encoding{"png small", format::png, "small"}, encoding{"exr fast", format::exr, "fast"},
          encoding{"exr small", format::exr, "small"}, encoding{"tiff", format::tiff, "fast"},
          encoding{"jpeg", format::jpeg, "fast"}, encoding{"webp", format::webp, "fast"}}) {
        for (int size : {512, 1024, 2048}) {
            add({.name = std::string(e.name) + " " + std::to_string(size),
                 .width = size,
                 .height = size,
                 .format = e.f,
                 .compression = e.compression});
        }
    }
    // Translucency: a float framebuffer and four channels.
    add({.name = "translucent 1024", .width = 1024, .height = 1024, .alpha = 0.5});
    add({.name = "translucent 1024 exr",
         .width = 1024,
         .height = 1024,
         .alpha = 0.5,
         .format = format::exr});
    // Several features at once.
    add({.name = "empty 1024", .width = 1024, .height = 1024, .objects = shape::none});
    add({.name = "2048 samples 4, fragment 8 lights, 256x128, exr small",
         .width = 2048,
         .height = 2048,
         .samples = 4,
         .shading = "fragment",
         .lights = 8,
         .slices = 256,
         .format = format::exr,
         .compression = "small"});
    add({.name = "1024 samples 8, vertex 16 lights, 1024x512, tiff",
         .width = 1024,
         .height = 1024,
         .samples = 8,
         .lights = 16,
         .slices = 1024,
         .format = format::tiff});
    add({.name = "4096 samples 2, fragment 16 lights, 1024x1024, png (the tiny scene of 16 lights)",
         .width = 4096,
         .height = 4096,
         .samples = 2,
         .shading = "fragment",
         .lights = 16,
         .slices = 1024,
         .stacks = 1024});
    // The standard scenes.
    add({.name = "S1", .text = bench::s1().request(0)});
    add({.name = "S2", .text = bench::s2().request(0)});
    add({.name = "S3", .text = bench::s3().request(0)});
    add({.name = "S4", .text = bench::s4().request(0)});
    return d;
}

struct measured {
    std::string name;
    renderer::render_cost_features features;
    double ms = 0;      // CPU time of the process: the renderer's thread and its rasterisers
    double wall_ms = 0; // for comparison; on a shared machine, what the others leave
};

double process_cpu_ms() {
    timespec now{};
    ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &now);
    return double(now.tv_sec) * 1e3 + double(now.tv_nsec) / 1e6;
}

// The scene's shader variant at 16 x 16 with one box: rendered before each timed run, it
// compiles the program on the first (variants are few and cached by every worker) and makes
// the timed render allocate its framebuffer again, as a request whose image differs from its
// worker's last one does.
protocol::scene warm_up_of(const protocol::scene& scene) {
    protocol::scene small = scene;
    small.image.width = 16;
    small.image.height = 16;
    small.objects.clear();
    small.objects.push_back({protocol::box{}, {}, glm::dmat4(1.0)});
    return small;
}

// The least of `runs` renders + read-backs + encodes (one when the first costs more than 3 s:
// the noise of one such run is small beside its cost, and the bench stays within minutes).
std::optional<measured> time_scene(renderer::scene_renderer& r, const protocol::scene& scene,
                                   renderer::image_format format, int runs) {
    const renderer::render_options options{renderer::wants_float_samples(format)};
    const protocol::scene warm_up = warm_up_of(scene);
    std::vector<double> cpu, wall;
    for (int i = 0; i < runs && !(i == 1 && cpu.front() > 3000); ++i) {
        r.render(warm_up, options);
        const auto start = clock_type::now();
        const double cpu_start = process_cpu_ms();
        const auto rendered = r.render(scene, options);
        if (!rendered.picture) {
            std::fprintf(stderr, "bench_cost_fit: render failed: %s\n", rendered.error.c_str());
            return std::nullopt;
        }
        const auto encoded = renderer::encode(*rendered.picture, format, scene.output.compression);
        if (!encoded.error.empty()) {
            std::fprintf(stderr, "bench_cost_fit: encode failed: %s\n", encoded.error.c_str());
            return std::nullopt;
        }
        cpu.push_back(process_cpu_ms() - cpu_start);
        wall.push_back(ms_since(start));
    }
    measured out;
    out.ms = *std::min_element(cpu.begin(), cpu.end());
    out.wall_ms = *std::min_element(wall.begin(), wall.end());
    return out;
}

// Non-negative least squares (Lawson and Hanson, 1974): the x >= 0 minimising |A x - b|.
// Columns are scaled to unit length first, which keeps the small normal-equation solves well
// conditioned when features differ by orders of magnitude.
using matrix = std::vector<std::vector<double>>; // rows

std::vector<double> solve_square(matrix m, std::vector<double> v) {
    const std::size_t n = v.size();
    for (std::size_t c = 0; c < n; ++c) {
        std::size_t pivot = c;
        for (std::size_t r = c + 1; r < n; ++r) {
            if (std::abs(m[r][c]) > std::abs(m[pivot][c])) {
                pivot = r;
            }
        }
        std::swap(m[c], m[pivot]);
        std::swap(v[c], v[pivot]);
        for (std::size_t r = c + 1; r < n; ++r) {
            const double f = m[r][c] / m[c][c];
            for (std::size_t k = c; k < n; ++k) {
                m[r][k] -= f * m[c][k];
            }
            v[r] -= f * v[c];
        }
    }
    std::vector<double> x(n);
    for (std::size_t c = n; c-- > 0;) {
        double s = v[c];
        for (std::size_t k = c + 1; k < n; ++k) {
            s -= m[c][k] * x[k];
        }
        x[c] = s / m[c][c];
    }
    return x;
}

// Least squares on the columns in `passive`, the others held at 0.
std::vector<double> least_squares_on(const matrix& a, const std::vector<double>& b,
                                     const std::vector<bool>& passive) {
    const std::size_t n = passive.size();
    std::vector<std::size_t> columns;
    for (std::size_t j = 0; j < n; ++j) {
        if (passive[j]) {
            columns.push_back(j);
        }
    }
    matrix normal(columns.size(), std::vector<double>(columns.size(), 0));
    std::vector<double> rhs(columns.size(), 0);
    for (std::size_t r = 0; r < a.size(); ++r) {
        for (std::size_t i = 0; i < columns.size(); ++i) {
            rhs[i] += a[r][columns[i]] * b[r];
            for (std::size_t k = 0; k < columns.size(); ++k) {
                normal[i][k] += a[r][columns[i]] * a[r][columns[k]];
            }
        }
    }
    for (std::size_t i = 0; i < columns.size(); ++i) {
        normal[i][i] += 1e-12; // a column the rows never exercise stays solvable
    }
    const auto solved = solve_square(normal, rhs);
    std::vector<double> z(n, 0);
    for (std::size_t i = 0; i < columns.size(); ++i) {
        z[columns[i]] = solved[i];
    }
    return z;
}

std::vector<double> nnls(matrix a, const std::vector<double>& b) {
    const std::size_t n = a.empty() ? 0 : a.front().size();
    std::vector<double> scale(n, 0);
    for (const auto& row : a) {
        for (std::size_t j = 0; j < n; ++j) {
            scale[j] += row[j] * row[j];
        }
    }
    for (double& s : scale) {
        s = s > 0 ? std::sqrt(s) : 1;
    }
    for (auto& row : a) {
        for (std::size_t j = 0; j < n; ++j) {
            row[j] /= scale[j];
        }
    }
    std::vector<double> x(n, 0);
    std::vector<bool> passive(n, false);
    const auto gradient = [&] {
        std::vector<double> w(n, 0);
        for (std::size_t r = 0; r < a.size(); ++r) {
            double residual = b[r];
            for (std::size_t j = 0; j < n; ++j) {
                residual -= a[r][j] * x[j];
            }
            for (std::size_t j = 0; j < n; ++j) {
                w[j] += a[r][j] * residual;
            }
        }
        return w;
    };
    constexpr double tolerance = 1e-10;
    for (std::size_t outer = 0; outer < 3 * n; ++outer) {
        const auto w = gradient();
        std::optional<std::size_t> best;
        for (std::size_t j = 0; j < n; ++j) {
            if (!passive[j] && w[j] > tolerance && (!best || w[j] > w[*best])) {
                best = j;
            }
        }
        if (!best) {
            break;
        }
        passive[*best] = true;
        for (std::size_t inner = 0; inner < 3 * n; ++inner) {
            const auto z = least_squares_on(a, b, passive);
            double step = 1;
            bool feasible = true;
            for (std::size_t j = 0; j < n; ++j) {
                if (passive[j] && z[j] <= 0) {
                    feasible = false;
                    step = std::min(step, x[j] / (x[j] - z[j]));
                }
            }
            if (feasible) {
                x = z;
                break;
            }
            for (std::size_t j = 0; j < n; ++j) {
                x[j] += step * (z[j] - x[j]);
                if (passive[j] && x[j] <= tolerance) {
                    passive[j] = false;
                    x[j] = 0;
                }
            }
        }
    }
    for (std::size_t j = 0; j < n; ++j) {
        x[j] /= scale[j];
    }
    return x;
}

// Errors are relative to the measured cost, or to this when the cost is less: a 5 ms scene
// predicted at 10 ms is as good as right beside a limit of seconds, a 1 s scene predicted at
// 2 s is not. It keeps the many cheap scenes from pulling the fit away from the expensive
// ones, where llvmpipe's cost per pixel is about twice that of images that fit in cache.
constexpr double relative_from_ms = 100;

// Fits on every scene but `left_out` (none: all of them).
renderer::render_cost_model fit(const std::vector<measured>& scenes,
                                std::optional<std::size_t> left_out = std::nullopt) {
    const auto terms = renderer::render_cost_terms();
    matrix a;
    std::vector<double> b;
    for (std::size_t i = 0; i < scenes.size(); ++i) {
        if (left_out && *left_out == i) {
            continue;
        }
        const double scale = std::max(scenes[i].ms, relative_from_ms);
        std::vector<double> row;
        for (const auto& term : terms) {
            row.push_back(scenes[i].features.*term.feature / scale);
        }
        a.push_back(std::move(row));
        b.push_back(scenes[i].ms / scale);
    }
    const auto x = nnls(std::move(a), b);
    renderer::render_cost_model model;
    for (std::size_t j = 0; j < terms.size(); ++j) {
        model.*terms[j].coefficient = x[j];
    }
    return model;
}

struct error_summary {
    double median_error = 0; // |predicted / measured - 1|
    double max_error = 0;
    int under_2x = 0; // predicted < measured / 2
    int over_2x = 0;  // predicted > 2 x measured
    std::size_t count = 0;
};

// Over the scenes that cost at least `from_ms`.
error_summary summarise(const std::vector<double>& predicted, const std::vector<measured>& s,
                        double from_ms = 0) {
    error_summary out;
    std::vector<double> errors;
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (s[i].ms < from_ms) {
            continue;
        }
        const double ratio = predicted[i] / s[i].ms;
        errors.push_back(std::abs(ratio - 1));
        out.under_2x += ratio < 0.5;
        out.over_2x += ratio > 2;
    }
    out.count = errors.size();
    out.median_error = median(errors);
    out.max_error = *std::max_element(errors.begin(), errors.end());
    return out;
}

} // namespace

int main(int argc, char** argv) {
    const int runs = argc > 1 ? std::max(1, std::atoi(argv[1])) : 3;
    // --only TEXT: just the scenes whose name contains TEXT, to look at a few (no fit).
    const std::string only = argc > 3 && std::string(argv[2]) == "--only" ? argv[3] : "";
    // Before the first context: llvmpipe reads it once (halfwayd_main.cpp does the same).
    ::setenv("LP_NUM_THREADS", "2", 0);
    const auto bench_start = clock_type::now();
    renderer::scene_renderer r(renderer::gl_context::create(), 0);
    std::printf("GL: %s; LP_NUM_THREADS=%s; geometry cache off; CPU time, least of %d\n\n",
                r.info().gl_renderer.c_str(), std::getenv("LP_NUM_THREADS"), runs);

    std::vector<measured> scenes;
    for (const spec& s : design()) {
        if (s.name.find(only) == std::string::npos) {
            continue;
        }
        const auto scene = make_scene(s);
        if (!scene) {
            return 1;
        }
        auto m = time_scene(r, *scene, s.format, runs);
        if (!m) {
            return 1;
        }
        m->name = s.name;
        m->features = renderer::cost_features(*scene, s.format);
        std::fprintf(stderr, "%-72s %9.1f ms CPU %9.1f ms wall\n", s.name.c_str(), m->ms,
                     m->wall_ms);
        scenes.push_back(std::move(*m));
    }

    if (!only.empty()) {
        return 0;
    }
    const renderer::render_cost_model model = fit(scenes);
    std::vector<double> predicted, held_out;
    for (std::size_t i = 0; i < scenes.size(); ++i) {
        predicted.push_back(renderer::estimate_render_ms(scenes[i].features, model));
        held_out.push_back(renderer::estimate_render_ms(scenes[i].features, fit(scenes, i)));
    }

    std::printf("| scene | wall ms | CPU ms | predicted ms | predicted / CPU | left out: "
                "predicted / CPU |\n|---|---|---|---|---|---|\n");
    for (std::size_t i = 0; i < scenes.size(); ++i) {
        std::printf("| %s | %.1f | %.1f | %.1f | %.2f | %.2f |\n", scenes[i].name.c_str(),
                    scenes[i].wall_ms, scenes[i].ms, predicted[i], predicted[i] / scenes[i].ms,
                    held_out[i] / scenes[i].ms);
    }
    std::printf("\n| scenes | fit | median error | max error | under-estimated > 2x | "
                "over-estimated > 2x |\n|---|---|---|---|---|---|\n");
    for (const double from : {0.0, relative_from_ms}) {
        for (const bool left_out : {false, true}) {
            const auto e = summarise(left_out ? held_out : predicted, scenes, from);
            std::printf("| %zu%s | %s | %.1f%% | %.1f%% | %d | %d |\n", e.count,
                        from > 0 ? " of >= 100 ms" : "",
                        left_out ? "each left out of its own" : "all", 100 * e.median_error,
                        100 * e.max_error, e.under_2x, e.over_2x);
        }
    }

    std::printf("\n| coefficient | ms | per |\n|---|---|---|\n");
    for (const auto& term : renderer::render_cost_terms()) {
        std::printf("| `%s` | %.4g | %s |\n", std::string(term.name).c_str(),
                    model.*term.coefficient, std::string(term.description).c_str());
    }
    std::printf("\nrender_cost.cpp initializer:\n    : ");
    for (const auto& term : renderer::render_cost_terms()) {
        std::printf("%s(%.4g), ", std::string(term.name).c_str(), model.*term.coefficient);
    }
    std::printf("msaa_samples(%u) {}\n", r.max_samples());
    std::printf("\nbench time %.0f s\n", ms_since(bench_start) / 1000);
    return 0;
}
