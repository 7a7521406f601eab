// The in-process bound of issue 6: parse -> render -> read back -> encode, in a loop on one
// renderer, with per-stage medians, for the standard scenes:
//   S1  512^2, sphere 64x32, one point light (the default scene)
//   S2  1024^2, three objects, four lights including a spot
//   S3  512^2, a 200k-triangle explicit mesh (a rippled 317 x 317 grid)
//   S4  2048^2, sphere 256x128
//
//   build/bench/bench_pipeline [REPEATS]        (default 9)
//   build/bench/bench_pipeline --bound SCENE [THREADS] [SECONDS] [WINDOWS]
//
// The first prints one markdown table (docs/performance.md) and the ratios measured in this one
// run: encode over render, the whole pipeline's rate, and cost growth against pixels (S1 -> S4's
// image, same scene) and against triangles (the default scene at 64x32 ... 1024x512). The second
// is the bound's throughput with THREADS renderers at once (bench/load.py runs it).

#include "standard_scenes.hpp"

#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/encoding/encode.hpp>
#include <halfway/renderer/gl/scene_renderer.hpp>
#include <halfway/renderer/prediction/auto_tessellation.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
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

// This thread's CPU time: the predictor runs on the worker's thread alone, so its CPU time is
// its cost without the other engineers' load this machine's wall clock carries.
double thread_cpu_ms() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return double(t.tv_sec) * 1e3 + double(t.tv_nsec) / 1e6;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

struct stages {
    double parse = 0, predict = 0, render = 0, readback = 0, encode = 0, total = 0;
    std::size_t bytes = 0;
    std::uint64_t triangles = 0;
};

stages measure(renderer::scene_renderer& r, const std::string& text, int repeats) {
    std::vector<double> parse, predict, render, readback, encode, total;
    stages out;
    for (int i = 0; i < repeats + 1; ++i) {
        const auto start = clock_type::now();
        auto parsed = protocol::parse_scene(text);
        const double parse_ms = ms_since(start);
        // What a halfwayd worker does before it draws: "auto" resolved, then the Halfway-Error
        // header's prediction (CPU time of this thread).
        const double predict_start = thread_cpu_ms();
        const auto resolved = renderer::resolve_auto_tessellation_and_predict(*parsed.value);
        const double predict_ms = thread_cpu_ms() - predict_start;
        (void)renderer::describe(resolved.predicted);
        auto rendered = r.render(*parsed.value);
        const auto encode_start = clock_type::now();
        const auto encoded = renderer::encode(*rendered.picture, renderer::image_format::png,
                                              parsed.value->output.compression);
        const double encode_ms = ms_since(encode_start);
        if (i == 0) {
            continue; // the first run compiles the program and sizes the framebuffer
        }
        parse.push_back(parse_ms);
        predict.push_back(predict_ms);
        render.push_back(rendered.timings.render_ms);
        readback.push_back(rendered.timings.readback_ms);
        encode.push_back(encode_ms);
        total.push_back(ms_since(start));
        out.bytes = encoded.bytes.size();
    }
    out.parse = median(parse);
    out.predict = median(predict);
    out.render = median(render);
    out.readback = median(readback);
    out.encode = median(encode);
    out.total = median(total);
    return out;
}

// The bound at a worker count: `threads` renderers, each on its own thread with its own
// context as halfwayd's workers are, parse -> render -> read back -> encode a different
// request of `scene` each time, without pause. After a warm-up second, completions are counted
// in `windows` consecutive windows of `seconds` each; prints each window's rate and their
// median, the figure bench/load.py sets end-to-end throughput against.
int run_bound(const std::string& scene, unsigned threads, double seconds, int windows) {
    const bench::scene_text text = bench::standard_scene(scene);
    if (text.before.empty()) {
        std::fprintf(stderr, "bench_pipeline: unknown scene %s (s1 ... s4)\n", scene.c_str());
        return 2;
    }
    std::atomic<std::uint64_t> next_request{0};
    std::vector<std::atomic<std::uint64_t>> completed(static_cast<std::size_t>(windows));
    std::atomic<unsigned> ready{0};
    std::atomic<bool> failed{false};
    clock_type::time_point start{};
    std::atomic<bool> started{false};
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < threads; ++t) {
        pool.emplace_back([&] {
            renderer::scene_renderer r(renderer::gl_context::create());
            const auto one = [&] {
                const auto parsed = protocol::parse_scene(text.request(next_request++));
                auto rendered = r.render(*parsed.value);
                if (!rendered.picture) {
                    failed = true;
                    return;
                }
                renderer::encode(*rendered.picture, renderer::image_format::png,
                                 parsed.value->output.compression);
            };
            one(); // compiles the program, sizes the framebuffer
            ++ready;
            while (!started) {
                std::this_thread::yield();
            }
            while (!failed) {
                one();
                const double at = std::chrono::duration<double>(clock_type::now() - start).count();
                const int window = static_cast<int>(std::floor((at - 1.0) / seconds));
                if (window >= windows) {
                    break;
                }
                if (window >= 0) {
                    ++completed[static_cast<std::size_t>(window)];
                }
            }
        });
    }
    while (ready < threads) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    start = clock_type::now();
    started = true;
    for (auto& thread : pool) {
        thread.join();
    }
    if (failed) {
        std::fprintf(stderr, "bench_pipeline: a render failed\n");
        return 1;
    }
    std::vector<double> rates;
    std::printf("bound %s threads=%u LP_NUM_THREADS=%s windows:", scene.c_str(), threads,
                std::getenv("LP_NUM_THREADS") ? std::getenv("LP_NUM_THREADS") : "(unset)");
    for (const auto& count : completed) {
        rates.push_back(double(count) / seconds);
        std::printf(" %.1f", rates.back());
    }
    std::printf(" renders/s; median %.1f\n", median(rates));
    return 0;
}

} // namespace

int main(int argc, char** argv) {
    if (argc > 1 && std::string(argv[1]) == "--bound") {
        if (argc < 3) {
            std::fprintf(stderr, "usage: bench_pipeline --bound s1|s2|s3|s4 [THREADS] [SECONDS] "
                                 "[WINDOWS]\n");
            return 2;
        }
        const unsigned threads = argc > 3 ? unsigned(std::max(1, std::atoi(argv[3]))) : 1;
        const double seconds = argc > 4 ? std::max(0.1, std::atof(argv[4])) : 2.0;
        const int windows = argc > 5 ? std::max(1, std::atoi(argv[5])) : 5;
        return run_bound(argv[2], threads, seconds, windows);
    }
    const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 9;
    // Without the geometry cache: every render here builds and uploads its mesh, as the first
    // render of a mesh does (bench/light_change.py measures what the caches save after it).
    renderer::scene_renderer r(renderer::gl_context::create(), 0);
    std::printf("GL: %s; medians of %d after one warm-up run\n\n", r.info().gl_renderer.c_str(),
                repeats);
    struct named {
        const char* name;
        std::string text;
    };
    const std::vector<named> scenes{
        {"S1 512², sphere 64×32, 1 light", bench::s1().request(0)},
        {"S2 1024², 3 objects, 4 lights (spot)", bench::s2().request(0)},
        {"S3 512², 200k-triangle mesh", bench::s3().request(0)},
        {"S4 2048², sphere 256×128", bench::s4().request(0)}};
    std::printf("| scene | body KB | parse ms | predict ms (CPU) | render ms | read-back ms | "
                "encode ms | total ms | renders/s | PNG KB | encode / (render + read-back) | "
                "predict / (render + read-back) |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const auto& [name, text] : scenes) {
        const auto s = measure(r, text, repeats);
        std::printf(
            "| %s | %.0f | %.2f | %.3f | %.2f | %.2f | %.2f | %.2f | %.1f | %.0f | %.2f | %.3f |\n",
            name, double(text.size()) / 1024, s.parse, s.predict, s.render, s.readback, s.encode,
            s.total, 1000 / s.total, double(s.bytes) / 1024, s.encode / (s.render + s.readback),
            s.predict / (s.render + s.readback));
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
        const auto s = measure(r, bench::sphere_scene(size, 64).request(0), repeats);
        by_pixels.push_back({double(size) * size, s.render + s.readback});
        std::printf("| %d² | %d | %.2f | %.2f |\n", size, size * size, s.render + s.readback,
                    s.encode);
    }
    std::vector<std::pair<double, double>> by_triangles;
    std::printf("\n| tessellation | triangles | render + read-back ms |\n|---|---|---|\n");
    for (const int slices : {64, 128, 256, 512, 1024}) {
        const auto s = measure(r, bench::sphere_scene(512, slices).request(0), repeats);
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
