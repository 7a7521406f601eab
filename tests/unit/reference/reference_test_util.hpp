#pragma once

// Helpers of the reference-lighting tests: build a one-object scene from JSON pieces and compare
// colours component by component, always checking that every component is finite.

#include "reference_lighting.hpp"

#include <halfway/protocol/parse.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <string_view>

namespace halfway::test {

// A valid scene from JSON text; throws (a test failure) with the first fault otherwise.
inline protocol::scene parse_reference_scene(std::string_view text) {
    auto result = protocol::parse_scene(text);
    if (!result.value) {
        throw std::runtime_error("scene does not parse: " + result.faults.front().detail + " in " +
                                 std::string(text));
    }
    return *result.value;
}

struct scene_parts {
    std::string camera = R"({"eye": [0, 0, 3]})";
    std::string lights = "[]";
    // Diffuse-only white by default, so that a colour reads as N.L.
    std::string material =
        R"({"ambient": [0, 0, 0], "diffuse": [1, 1, 1], "specular": [0, 0, 0], "shininess": 0})";
    std::string transform = "[]";
    std::string model = "blinn-phong";
    std::string ambient = "[0, 0, 0]";
};

// One sphere object (its mesh does not matter: the tests shade chosen points).
inline protocol::scene make_scene(const scene_parts& parts) {
    const std::string text = R"({"camera": )" + parts.camera + R"(, "model": ")" + parts.model +
                             R"(", "ambient": )" + parts.ambient + R"(, "lights": )" +
                             parts.lights +
                             R"(, "objects": [{"mesh": {"sphere": {}}, "material": )" +
                             parts.material + R"(, "transform": )" + parts.transform + "}]}";
    return parse_reference_scene(text);
}

// The colour of one object-space point of the scene's first object.
inline glm::dvec4 colour_at(const protocol::scene& scene, glm::dvec3 position, glm::dvec3 normal,
                            bool clamp = true) {
    return reference_vertex_colour(scene, scene.objects.at(0), position, normal, clamp);
}

inline ::testing::AssertionResult colour_near(const glm::dvec4& actual, const glm::dvec4& expected,
                                              double tolerance = 1e-12) {
    for (int i = 0; i < 4; ++i) {
        if (!std::isfinite(actual[i]) || !(std::abs(actual[i] - expected[i]) <= tolerance)) {
            return ::testing::AssertionFailure()
                   << "component " << i << ": got (" << actual.r << ", " << actual.g << ", "
                   << actual.b << ", " << actual.a << "), expected (" << expected.r << ", "
                   << expected.g << ", " << expected.b << ", " << expected.a << ")";
        }
    }
    return ::testing::AssertionSuccess();
}

inline bool all_finite(const glm::dvec4& c) {
    return std::isfinite(c.r) && std::isfinite(c.g) && std::isfinite(c.b) && std::isfinite(c.a);
}

// A grey colour with alpha 1: what the white diffuse-only material gives for one light.
inline glm::dvec4 grey(double v) {
    return {v, v, v, 1};
}

} // namespace halfway::test
