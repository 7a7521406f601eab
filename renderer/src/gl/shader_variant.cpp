#include "gl/shader_variant.hpp"

#include <string_view>

namespace halfway::renderer {

// Embedded from shaders/ by halfway_embed (renderer/CMakeLists.txt).
std::string_view lighting_glsl();
std::string_view scene_vert_glsl();
std::string_view scene_frag_glsl();

namespace {

std::string sum_of_lights(const shader_variant& variant) {
    // One call per light with its kind as literal constants: the GLSL compiler folds the
    // branches of light_term away, so a directional light never evaluates a distance.
    std::string sum = "vec3(0.0)";
    for (std::size_t i = 0; i < variant.lights.size(); ++i) {
        const light_variant& l = variant.lights[i];
        const auto flag = [](bool b) {
            return b ? "true" : "false";
        };
        sum += " + light_term(" + std::to_string(i) + ", P, N, V, has_normal, " +
               flag(l.directional) + ", " + flag(l.attenuated) + ", " + flag(l.spot) + ")";
    }
    return sum;
}

std::string preamble(const shader_variant& variant) {
    const bool per_vertex = variant.shading == protocol::shading_mode::vertex;
    std::string text = "#version 450 core\n";
    text += "#define SHADE_PER_VERTEX " + std::string(per_vertex ? "1" : "0") + "\n";
    text += "#define LIGHT_COUNT " + std::to_string(variant.lights.size()) + "\n";
    text += "#define ORTHOGRAPHIC " + std::string(variant.orthographic ? "1" : "0") + "\n";
    text += "#define MODEL_PHONG " +
            std::string(variant.model == protocol::lighting_model::phong ? "1" : "0") + "\n";
    text += "#define CLAMP_COLOUR " + std::string(variant.clamp_colour ? "1" : "0") + "\n";
    text += "#define SUM_LIGHTS(P, N, V, has_normal) (" + sum_of_lights(variant) + ")\n";
    return text;
}

} // namespace

std::string vertex_source(const shader_variant& variant) {
    std::string source = preamble(variant);
    if (variant.shading == protocol::shading_mode::vertex) {
        source += lighting_glsl();
    }
    source += scene_vert_glsl();
    return source;
}

std::string fragment_source(const shader_variant& variant) {
    std::string source = preamble(variant);
    if (variant.shading == protocol::shading_mode::fragment) {
        source += lighting_glsl();
    }
    source += scene_frag_glsl();
    return source;
}

} // namespace halfway::renderer
