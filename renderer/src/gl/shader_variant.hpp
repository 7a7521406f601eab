#pragma once

#include <halfway/protocol/scene.hpp>

#include <compare>
#include <cstdint>
#include <string>
#include <vector>

namespace halfway::renderer {

// What one light needs from the shader: its kind and which optional terms it has. A light
// whose attenuation is [1, 0, 0] is not "attenuated": the factor would be 1.
struct light_variant {
    bool directional = false;
    bool attenuated = false;
    bool spot = false;

    auto operator<=>(const light_variant&) const = default;
};

// Everything that changes the GLSL source of a scene's program. Two scenes with equal variants
// share one compiled program (scene_renderer keeps a cache keyed by this), so the key holds
// nothing that uniforms can carry.
struct shader_variant {
    std::vector<light_variant> lights;
    protocol::shading_mode shading = protocol::shading_mode::vertex;
    protocol::lighting_model model = protocol::lighting_model::blinn_phong;
    bool orthographic = false;
    bool clamp_colour = true; // false for float output (EXR), which keeps values above 1

    auto operator<=>(const shader_variant&) const = default;
};

// The GLSL sources of a variant: the #version line, its definitions, shaders/lighting.glsl in
// the stage that lights, and shaders/scene.vert or scene.frag.
std::string vertex_source(const shader_variant& variant);
std::string fragment_source(const shader_variant& variant);

} // namespace halfway::renderer
