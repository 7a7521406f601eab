// The in-process bound of issue 6: parse -> render -> read back -> encode, in a loop on one
// renderer, with per-stage medians, for the standard scenes:
//   S1  512^2, sphere 64x32, one point light (the default scene)
//   S2  1024^2, three objects, four lights including a spot
//   S3  512^2, a 200k-triangle explicit mesh (a rippled 317 x 317 grid)
//   S4  2048^2, sphere 256x128
//
//   build/bench/bench_pipeline [REPEATS]        (default 9)
//
// Prints one markdown table (docs/performance.md) and the ratios measured in this one run:
// encode over render, the whole pipeline's rate, and cost growth against pixels (S1 -> S4's
// image, same scene) and against triangles (the default scene at 64x32 ... 1024x512).

#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/encode.hpp>
#include <halfway/renderer/scene_renderer.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

namespace protocol = halfway::protocol;
namespace renderer = halfway::renderer;

using clock_type = std::chrono::steady_clock;

double ms_since(clock_type::time_point start) {
    return std::chrono::duration<double, std::milli>(clock_type::now() - start).count();
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

std::string s2() {
    return R"({"image": {"width": 1024, "height": 1024},
        "lights": [{"position": [1, 2, 3, 1], "specular": [1, 1, 1]},
                   {"position": [-2, 1, 1, 0], "diffuse": [0.3, 0.4, 1]},
                   {"position": [0, 3, 0, 1], "spot": {"direction": [0, -1, 0], "cutoff": 30, "exponent": 4}},
                   {"position": [0, 0, 5, 1], "attenuation": [1, 0.1, 0.01], "diffuse": [0.4, 0.4, 0.4]}],
        "objects": [{"mesh": {"sphere": {"slices": 64, "stacks": 32}}, "transform": [{"translate": [-0.6, 0, 0]}, {"scale": [0.5, 0.5, 0.5]}],
                     "material": {"diffuse": [1, 0.8, 0], "specular": [1, 1, 1], "shininess": 60}},
                    {"mesh": {"torus": {}}, "transform": [{"translate": [0.6, 0, 0]}, {"rotate": {"angle": 60, "axis": [1, 0, 0]}}, {"scale": [0.6, 0.6, 0.6]}],
                     "material": {"diffuse": [0.2, 0.6, 1], "specular": [1, 1, 1], "shininess": 20}},
                    {"mesh": {"plane": {"size": [6, 6]}}, "transform": [{"translate": [0, -0.7, 0]}],
                     "material": {"diffuse": [0.6, 0.6, 0.6]}}]})";
}

// A rippled grid of n x n vertices, 2 (n - 1)^2 triangles: n = 317 gives 200,000.
std::string s3(int n = 317) {
    std::string positions;
    std::string triangles;
    positions.reserve(std::size_t(n) * n * 30);
    char number[64];
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            const double x = -1 + 2.0 * j / (n - 1);
            const double y = -1 + 2.0 * i / (n - 1);
            const double z = 0.05 * std::sin(12 * x) * std::cos(12 * y);
            std::snprintf(number, sizeof number, "%s%.5f,%.5f,%.5f", positions.empty() ? "" : ",",
                          x, y, z);
            positions += number;
        }
    }
    for (int i = 0; i + 1 < n; ++i) {
        for (int j = 0; j + 1 < n; ++j) {
            const int a = i * n + j;
            const int b = a + 1;
            const int c = a + n;
            const int d = c + 1;
            std::snprintf(number, sizeof number, "%s%d,%d,%d,%d,%d,%d",
                          triangles.empty() ? "" : ",", a, b, d, a, d, c);
            triangles += number;
        }
    }
    return R"({"image": {"width": 512, "height": 512},
        "camera": {"eye": [0, -1.5, 2.5]},
        "lights": [{"position": [1, 2, 3, 1], "specular": [1, 1, 1]}],
        "objects": [{"mesh": {"positions": [)" +
           positions + R"(], "triangles": [)" + triangles + R"(]},
                     "material": {"diffuse": [0.7, 0.6, 0.5], "specular": [0.5, 0.5, 0.5], "shininess": 30}}]})";
}

// The default scene's sphere, light and material at another size and tessellation.
std::string sphere_scene(int size, int slices) {
    char out[1024];
    std::snprintf(out, sizeof out, R"({"image": {"width": %d, "height": %d},
        "lights": [{"position": [1, 2, 3, 1], "ambient": [1, 0, 0, 1], "diffuse": [1, 0, 0, 1], "specular": [1, 0, 0, 1]}],
        "materials": {"gold": {"ambient": [0.2, 0.2, 0.2, 1], "diffuse": [1, 0.8, 0, 1], "specular": [1, 1, 1, 1], "shininess": 100}},
        "objects": [{"mesh": {"sphere": {"radius": 1, "slices": %d, "stacks": %d}}, "material": "gold"}]})",
                  size, size, slices, slices / 2);
    return out;
}

struct stages {
    double parse = 0, render = 0, readback = 0, encode = 0, total = 0;
    std::size_t bytes = 0;
    std::uint64_t triangles = 0;
};

stages measure(renderer::scene_renderer& r, const std::string& text, int repeats) {
    std::vector<double> parse, render, readback, encode, total;
    stages out;
    for (int i = 0; i < repeats + 1; ++i) {
        const auto start = clock_type::now();
        auto parsed = protocol::parse_scene(text);
        const double parse_ms = ms_since(start);
        auto rendered = r.render(*parsed.value);
        const auto encode_start = clock_type::now();
        const auto encoded = renderer::encode(*rendered.picture, renderer::image_format::png,
                                              parsed.value->output.compression);
        const double encode_ms = ms_since(encode_start);
        if (i == 0) {
            continue; // the first run compiles the program and sizes the framebuffer
        }
        parse.push_back(parse_ms);
        render.push_back(rendered.timings.render_ms);
        readback.push_back(rendered.timings.readback_ms);
        encode.push_back(encode_ms);
        total.push_back(ms_since(start));
        out.bytes = encoded.bytes.size();
    }
    out.parse = median(parse);
    out.render = median(render);
    out.readback = median(readback);
    out.encode = median(encode);
    out.total = median(total);
    return out;
}

} // namespace

int main(int argc, char** argv) {
    const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 9;
    renderer::scene_renderer r(renderer::gl_context::create());
    std::printf("GL: %s; medians of %d after one warm-up run\n\n", r.info().gl_renderer.c_str(),
                repeats);
    struct named {
        const char* name;
        std::string text;
    };
    const std::vector<named> scenes{{"S1 512², sphere 64×32, 1 light", sphere_scene(512, 64)},
                                    {"S2 1024², 3 objects, 4 lights (spot)", s2()},
                                    {"S3 512², 200k-triangle mesh", s3()},
                                    {"S4 2048², sphere 256×128", sphere_scene(2048, 256)}};
    std::printf("| scene | body KB | parse ms | render ms | read-back ms | encode ms | total ms | "
                "renders/s | PNG KB | encode / (render + read-back) |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
    for (const auto& [name, text] : scenes) {
        const auto s = measure(r, text, repeats);
        std::printf("| %s | %.0f | %.2f | %.2f | %.2f | %.2f | %.2f | %.1f | %.0f | %.2f |\n", name,
                    double(text.size()) / 1024, s.parse, s.render, s.readback, s.encode, s.total,
                    1000 / s.total, double(s.bytes) / 1024, s.encode / (s.render + s.readback));
    }
    // Growth against pixels: the default scene's sphere at 256^2 ... 2048^2; against triangles:
    // 512^2 with 64x32 ... 1024x512. Fitted as cost = a + b x in a least-squares line.
    const auto fit = [](const std::vector<std::pair<double, double>>& points) {
        double sx = 0, sy = 0, sxx = 0, sxy = 0;
        for (const auto& [x, y] : points) {
            sx += x;
            sy += y;
            sxx += x * x;
            sxy += x * y;
        }
        const double n = double(points.size());
        const double b = (n * sxy - sx * sy) / (n * sxx - sx * sx);
        return std::pair{(sy - b * sx) / n, b};
    };
    std::vector<std::pair<double, double>> by_pixels;
    std::printf("\n| image | pixels | render + read-back ms | encode ms |\n|---|---|---|---|\n");
    for (const int size : {256, 512, 1024, 2048}) {
        const auto s = measure(r, sphere_scene(size, 64), repeats);
        by_pixels.push_back({double(size) * size, s.render + s.readback});
        std::printf("| %d² | %d | %.2f | %.2f |\n", size, size * size, s.render + s.readback,
                    s.encode);
    }
    std::vector<std::pair<double, double>> by_triangles;
    std::printf("\n| tessellation | triangles | render + read-back ms |\n|---|---|---|\n");
    for (const int slices : {64, 128, 256, 512, 1024}) {
        const auto s = measure(r, sphere_scene(512, slices), repeats);
        const double triangles = 2.0 * slices * (slices / 2 - 1);
        by_triangles.push_back({triangles, s.render + s.readback});
        std::printf("| %d×%d | %.0f | %.2f |\n", slices, slices / 2, triangles,
                    s.render + s.readback);
    }
    const auto [pa, pb] = fit(by_pixels);
    const auto [ta, tb] = fit(by_triangles);
    std::printf("\nfit: render + read-back = %.2f ms + %.3f ms per megapixel (S1's sphere)\n", pa,
                pb * 1e6);
    std::printf("fit: render + read-back = %.2f ms + %.3f ms per 100k triangles (512²)\n", ta,
                tb * 1e5);
    return 0;
}
