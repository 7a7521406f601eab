#include <halfway/protocol/parse.hpp>
#include <halfway/server/ops/canary.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace halfway::server {

namespace {

// Colours chosen so that no channel clips and none is near a rounding tie: the covered pixels
// are (0.67, 0.59, 0.385) -> (171, 150, 98), the background (0, 0.5, 1) -> (0, 128, 255).
constexpr std::string_view canary_json = R"({
  "image": {"width": 16, "height": 16, "background": [0, 0.5, 1, 1]},
  "camera": {"projection": "orthographic", "left": -1, "right": 1, "bottom": -1, "top": 1},
  "ambient": [0.1, 0.1, 0.1, 1],
  "lights": [{"position": [0, 0, 1, 0], "frame": "eye", "ambient": [0.25, 0.25, 0.25, 1],
              "diffuse": [1, 1, 1, 1], "specular": [1, 1, 1, 1]}],
  "objects": [{"mesh": {"positions": [-0.5, -0.5, 0, 0.5, -0.5, 0, 0.5, 0.5, 0, -0.5, 0.5, 0],
                        "faces": [[0, 1, 2, 3]]},
               "material": {"ambient": [0.2, 0.4, 0.6, 1], "diffuse": [0.5, 0.25, 0.125, 1],
                            "specular": [0.1, 0.2, 0.05, 1], "shininess": 20}}]
})";

protocol::scene parse_canary() {
    auto parsed = protocol::parse_scene(canary_json);
    if (!parsed.value) {
        throw std::logic_error("the canary scene does not parse");
    }
    return std::move(*parsed.value);
}

int level(double value) {
    return static_cast<int>(std::lround(std::clamp(value, 0.0, 1.0) * 255.0));
}

// The 8-bit RGB of one pixel; rows are top to bottom (docs/protocol.md section 8).
std::string compare_pixel(const renderer::image& picture, std::uint32_t x, std::uint32_t y,
                          const protocol::rgba& expected, const char* what) {
    const std::size_t at = (std::size_t{y} * picture.width + x) * picture.channels;
    for (std::uint32_t c = 0; c < 3; ++c) {
        const int got = picture.samples_8bit[at + c];
        const int want = level(expected[static_cast<int>(c)]);
        if (std::abs(got - want) > 1) {
            return std::string(what) + " pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                   ") channel " + std::to_string(c) + " is " + std::to_string(got) + ", expected " +
                   std::to_string(want);
        }
    }
    return {};
}

} // namespace

const protocol::scene& canary_scene() {
    static const protocol::scene scene = parse_canary();
    return scene;
}

std::string check_canary(const renderer::image& picture) {
    const auto& scene = canary_scene();
    if (picture.width != scene.image.width || picture.height != scene.image.height ||
        picture.channels < 3 || picture.samples_8bit.size() != picture.sample_count()) {
        return "the canary image has the wrong size or format";
    }
    const auto& surface = scene.objects.front().surface;
    const auto& light = scene.lights.front();
    const protocol::rgba lit = surface.emission + scene.ambient * surface.ambient +
                               light.ambient * surface.ambient + light.diffuse * surface.diffuse +
                               light.specular * surface.specular;
    // The square covers the middle half of the image: pixels 4 to 11 on both axes.
    for (const auto& [x, y] : {std::pair{7u, 7u}, std::pair{8u, 8u}, std::pair{5u, 10u}}) {
        if (auto why = compare_pixel(picture, x, y, lit, "lit"); !why.empty()) {
            return why;
        }
    }
    for (const auto& [x, y] : {std::pair{0u, 0u}, std::pair{15u, 15u}, std::pair{1u, 14u}}) {
        if (auto why = compare_pixel(picture, x, y, scene.image.background, "background");
            !why.empty()) {
            return why;
        }
    }
    return {};
}

} // namespace halfway::server
