// The Halfway-Error header's prediction alone, as a halfwayd worker computes it before it draws
// (renderer::resolve_auto_tessellation_and_predict), for the standard scenes:
//
//   build/bench/bench_predict [REPEATS] [SCENE]    (default 9; S1, S2, S4 and "S1 auto", or
//                                                   only SCENE)
//
// Built from the predictor's sources without GL or OpenImageIO, so that it runs under
// `valgrind --tool=callgrind` (libhwy, which OpenImageIO loads, stops valgrind at start-up):
// bench/predict_callgrind.py prints the instruction counts per prediction. Prints, per scene,
// the header, the median CPU time of this thread and the number of requests; every request is
// a different scene (bench/standard_scenes.hpp), as in the bound.

#include "standard_scenes.hpp"

#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/prediction/auto_tessellation.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <time.h>
#include <vector>

namespace {

namespace bench = halfway::bench;
namespace protocol = halfway::protocol;
namespace renderer = halfway::renderer;

double thread_cpu_ms() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return double(t.tv_sec) * 1e3 + double(t.tv_nsec) / 1e6;
}

// S1 with "slices": "auto" and "stacks": "auto" (max_error 1): the predictor both chooses the
// tessellation and predicts the frame's error.
bench::scene_text s1_auto() {
    bench::scene_text text = bench::s1();
    const std::string fixed = R"("slices": 64, "stacks": 32)";
    text.after.replace(text.after.find(fixed), fixed.size(),
                       R"("slices": "auto", "stacks": "auto", "max_error": 1)");
    return text;
}

} // namespace

int main(int argc, char** argv) {
    const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 9;
    const std::string only = argc > 2 ? argv[2] : "";
    struct named {
        const char* name;
        bench::scene_text text;
    };
    const std::vector<named> scenes{
        {"S1", bench::s1()}, {"S2", bench::s2()}, {"S4", bench::s4()}, {"S1 auto", s1_auto()}};
    for (const auto& [name, text] : scenes) {
        if (!only.empty() && only != name) {
            continue;
        }
        std::vector<double> cpu;
        std::string header;
        for (int i = 0; i < repeats; ++i) {
            auto parsed = protocol::parse_scene(text.request(std::uint64_t(i)));
            if (!parsed.value) {
                std::fprintf(stderr, "bench_predict: %s does not parse\n", name);
                return 1;
            }
            const double start = thread_cpu_ms();
            header = renderer::describe(
                renderer::resolve_auto_tessellation_and_predict(*parsed.value).predicted);
            cpu.push_back(thread_cpu_ms() - start);
        }
        std::sort(cpu.begin(), cpu.end());
        std::printf("%-8s Halfway-Error: %-22s median %.3f ms CPU of %d\n", name, header.c_str(),
                    cpu[cpu.size() / 2], repeats);
    }
    return 0;
}
