// PNG encoding cost against size, for the choice of the default deflate level and row filter.
//
//   build/bench/bench_png_encode [REPEATS]
//
// Renders two scenes once (S1, the default scene at 512 x 512; and a 1024 x 1024 scene with
// several lit objects and MSAA edges), then encodes each with every zlib level and row filter
// REPEATS times (default 7) and prints the median time, the size, and the ratio of encode time
// to the scene's render time, all measured in this one run.

#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/gl/scene_renderer.hpp>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

namespace protocol = halfway::protocol;
namespace renderer = halfway::renderer;

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

// The same writer calls as renderer::encode, with the level and filter open.
std::vector<unsigned char> encode_png(const renderer::image& picture, int level, int filter) {
    std::vector<unsigned char> bytes;
    OIIO::Filesystem::IOVecOutput memory(bytes);
    OIIO::Filesystem::IOProxy* proxy = &memory;
    auto output = OIIO::ImageOutput::create("out.png", &memory);
    OIIO::ImageSpec spec(int(picture.width), int(picture.height), int(picture.channels),
                         OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    spec.attribute("png:compressionLevel", level);
    spec.attribute("png:filter", filter);
    output->open("out.png", spec);
    output->write_image(OIIO::TypeDesc::UINT8, picture.samples_8bit.data());
    output->close();
    return bytes;
}

const char* filter_name(int filter) {
    switch (filter) {
    case 0:
        return "0 (OIIO default: libpng chooses)";
    case 8:
        return "8 none";
    case 16:
        return "16 sub";
    case 32:
        return "32 up";
    case 64:
        return "64 average";
    case 128:
        return "128 paeth";
    default:
        return "248 all (adaptive)";
    }
}

} // namespace

int main(int argc, char** argv) {
    const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 7;
    const std::string busy = R"({"image": {"width": 1024, "height": 1024, "samples": 4},
        "lights": [{"position": [1, 2, 3, 1], "specular": [1, 1, 1]},
                   {"position": [-2, 1, 1, 0], "diffuse": [0.3, 0.4, 1]},
                   {"position": [0, 3, 0, 1], "spot": {"direction": [0, -1, 0], "cutoff": 30, "exponent": 4}}],
        "objects": [{"mesh": {"sphere": {"slices": 64, "stacks": 32}}, "transform": [{"translate": [-0.6, 0, 0]}, {"scale": [0.5, 0.5, 0.5]}],
                     "material": {"diffuse": [1, 0.8, 0], "specular": [1, 1, 1], "shininess": 60}},
                    {"mesh": {"torus": {}}, "transform": [{"translate": [0.6, 0, 0]}, {"rotate": {"angle": 60, "axis": [1, 0, 0]}}, {"scale": [0.6, 0.6, 0.6]}],
                     "material": {"diffuse": [0.2, 0.6, 1], "specular": [1, 1, 1], "shininess": 20}},
                    {"mesh": {"plane": {"size": [6, 6]}}, "transform": [{"translate": [0, -0.7, 0]}],
                     "material": {"diffuse": [0.6, 0.6, 0.6]}}]})";
    renderer::scene_renderer r(renderer::gl_context::create());
    std::printf("GL: %s\n\n", r.info().gl_renderer.c_str());
    struct named_scene {
        const char* name;
        std::string text;
    };
    for (const auto& [name, text] :
         {named_scene{"S1 default 512x512", std::string(protocol::default_scene_json())},
          named_scene{"busy 1024x1024 MSAA 4", busy}}) {
        const auto scene = protocol::parse_scene(text).value.value();
        std::vector<double> render_ms;
        renderer::image picture;
        for (int i = 0; i < repeats; ++i) {
            auto result = r.render(scene);
            render_ms.push_back(result.timings.render_ms + result.timings.readback_ms);
            picture = std::move(*result.picture);
        }
        const double render_median = median(render_ms);
        std::printf("## %s: render + read-back median %.2f ms, raw %zu bytes\n\n", name,
                    render_median, picture.samples_8bit.size());
        std::printf("| level | filter | encode ms (median of %d) | bytes | encode / render |\n",
                    repeats);
        std::printf("|---|---|---|---|---|\n");
        for (int level : {0, 1, 3, 6, 9}) {
            for (int filter : {0, 8, 16, 32, 64, 128, 248}) {
                std::vector<double> times;
                std::size_t size = 0;
                for (int i = 0; i < repeats; ++i) {
                    const auto start = std::chrono::steady_clock::now();
                    size = encode_png(picture, level, filter).size();
                    times.push_back(std::chrono::duration<double, std::milli>(
                                        std::chrono::steady_clock::now() - start)
                                        .count());
                }
                const double t = median(times);
                std::printf("| %d | %s | %.2f | %zu | %.2f |\n", level, filter_name(filter), t,
                            size, t / render_median);
            }
        }
        std::printf("\n");
    }
    return 0;
}
