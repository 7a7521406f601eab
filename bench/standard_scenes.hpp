#pragma once

// The standard scenes of issue 6, one definition for the in-process bound (pipeline.cpp) and
// the load generator (load.cpp):
//   S1  512^2, sphere 64x32, one point light (the default scene)
//   S2  1024^2, three objects, four lights including a spot
//   S3  512^2, a 200k-triangle explicit mesh (a rippled 317 x 317 grid)
//   S4  2048^2, sphere 256x128
//
// Each is text with one hole: the first light's x position. Filling it with a different value
// per request makes every request a different scene (a different ETag), so that neither the
// result cache nor single flight answers a benchmark's request without rendering it, while
// the pixels barely change (1 + 1e-9 i moves the light by nanometres).

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace halfway::bench {

struct scene_text {
    std::string before; // up to the first light's x position
    std::string after;  // the rest
    // Request i puts the light at light_x + light_step i (a user's scene: its own x, and a step
    // relative to it so that it is not lost in the double's rounding).
    double light_x = 1;
    double light_step = 1e-9;

    std::string with_light_x(double x) const {
        char number[32];
        std::snprintf(number, sizeof number, "%.17g", x);
        return before + number + after;
    }
    // The scene for the i-th request of a run.
    std::string request(std::uint64_t i) const {
        return with_light_x(light_x + light_step * double(i));
    }
    std::size_t size() const { return before.size() + after.size() + 1; }
};

// The default scene's sphere, light and material at another size and tessellation; S1 is
// sphere_scene(512, 64) and S4 sphere_scene(2048, 256).
inline scene_text sphere_scene(int size, int slices) {
    char head[128];
    std::snprintf(head, sizeof head, R"({"image": {"width": %d, "height": %d},
        "lights": [{"position": [)",
                  size, size);
    char tail[768];
    std::snprintf(
        tail, sizeof tail,
        R"(, 2, 3, 1], "ambient": [1, 0, 0, 1], "diffuse": [1, 0, 0, 1], "specular": [1, 0, 0, 1]}],
        "materials": {"gold": {"ambient": [0.2, 0.2, 0.2, 1], "diffuse": [1, 0.8, 0, 1], "specular": [1, 1, 1, 1], "shininess": 100}},
        "objects": [{"mesh": {"sphere": {"radius": 1, "slices": %d, "stacks": %d}}, "material": "gold"}]})",
        slices, slices / 2);
    return {head, tail};
}

inline scene_text s1() {
    return sphere_scene(512, 64);
}

inline scene_text s2() {
    return {R"({"image": {"width": 1024, "height": 1024},
        "lights": [{"position": [)",
            R"(, 2, 3, 1], "specular": [1, 1, 1]},
                   {"position": [-2, 1, 1, 0], "diffuse": [0.3, 0.4, 1]},
                   {"position": [0, 3, 0, 1], "spot": {"direction": [0, -1, 0], "cutoff": 30, "exponent": 4}},
                   {"position": [0, 0, 5, 1], "attenuation": [1, 0.1, 0.01], "diffuse": [0.4, 0.4, 0.4]}],
        "objects": [{"mesh": {"sphere": {"slices": 64, "stacks": 32}}, "transform": [{"translate": [-0.6, 0, 0]}, {"scale": [0.5, 0.5, 0.5]}],
                     "material": {"diffuse": [1, 0.8, 0], "specular": [1, 1, 1], "shininess": 60}},
                    {"mesh": {"torus": {}}, "transform": [{"translate": [0.6, 0, 0]}, {"rotate": {"angle": 60, "axis": [1, 0, 0]}}, {"scale": [0.6, 0.6, 0.6]}],
                     "material": {"diffuse": [0.2, 0.6, 1], "specular": [1, 1, 1], "shininess": 20}},
                    {"mesh": {"plane": {"size": [6, 6]}}, "transform": [{"translate": [0, -0.7, 0]}],
                     "material": {"diffuse": [0.6, 0.6, 0.6]}}]})"};
}

// A rippled grid of n x n vertices, 2 (n - 1)^2 triangles: n = 317 gives 200,000.
inline scene_text s3(int n = 317) {
    std::string positions;
    std::string triangles;
    positions.reserve(std::size_t(n) * n * 30);
    char number[96];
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
    return {R"({"image": {"width": 512, "height": 512},
        "camera": {"eye": [0, -1.5, 2.5]},
        "lights": [{"position": [)",
            R"(, 2, 3, 1], "specular": [1, 1, 1]}],
        "objects": [{"mesh": {"positions": [)" +
                positions + R"(], "triangles": [)" + triangles + R"(]},
                     "material": {"diffuse": [0.7, 0.6, 0.5], "specular": [0.5, 0.5, 0.5], "shininess": 30}}]})"};
}

inline scene_text s4() {
    return sphere_scene(2048, 256);
}

// "s1" ... "s4"; an empty text for any other name.
inline scene_text standard_scene(std::string_view name) {
    if (name == "s1")
        return s1();
    if (name == "s2")
        return s2();
    if (name == "s3")
        return s3();
    if (name == "s4")
        return s4();
    return {};
}

} // namespace halfway::bench
