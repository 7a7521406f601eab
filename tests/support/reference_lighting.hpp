#pragma once

// An independent CPU evaluation of the lighting equation of docs/protocol.md section 3, in double
// precision, for tests only. The GPU renderer's per-vertex colours are checked against it, so
// it is a plain transcription of the protocol that shares nothing with renderer/: only the
// parsed scene types, GLM and the standard library. Nothing here produces NaN for a parsed
// scene whose colour products fit in a double.
//
// Thresholds (see reference_lighting.cpp for why):
// - the normal matrix's 3x3 is singular when |det| <= 1e-12 * |c0| |c1| |c2| (columns c_i);
// - a light is at the point when |Lpos - P| < 1e-12 * max(|P|, 1);
// - L + V is zero when |L + V| < 1e-12 (both unit vectors).

#include <halfway/protocol/scene.hpp>

#include <glm/glm.hpp>

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace halfway::test {

inline constexpr double reference_singular_threshold = 1e-12;
inline constexpr double reference_light_at_point_threshold = 1e-12;
inline constexpr double reference_halfway_threshold = 1e-12;

// The view matrix of the scene's camera: gluLookAt(eye, at, up), right-handed.
glm::dmat4 reference_view(const protocol::camera& view);

// One light in eye coordinates, with everything the equation reads.
struct eye_space_light {
    glm::dvec4 position;                      // eye space, homogeneous; w == 0: directional
    std::optional<glm::dvec3> spot_direction; // eye space, normalized; absent: no spot
    double spot_cos_cutoff = -1;              // cos(cutoff), exactly 0 at 90 degrees
    double spot_exponent = 0;
    protocol::rgba ambient;  // I_a
    protocol::rgba diffuse;  // I_d
    protocol::rgba specular; // I_s
    glm::dvec3 attenuation;  // constant, linear, quadratic; unused when directional
    bool directional = false;
    const protocol::light* source = nullptr; // the scene's light this one was made from
};

// The scene's lights in eye space. Frame "world": the position is transformed by the view
// matrix as a homogeneous point, the spot direction as a direction (the upper 3x3). Frame
// "eye": as given. A spot with cutoff 180 (which a parsed scene never holds) is no spot.
std::vector<eye_space_light> reference_lights(const protocol::scene& scene);

// A matrix proportional, by a positive factor, to the normal matrix of the 3x3 `model_view`:
// its inverse transpose, or, where that 3x3 is singular (threshold above), its cofactor
// matrix. Only its direction matters: the lighting normalizes N = NormalMatrix * n.
glm::dmat3 reference_normal_matrix(const glm::dmat3& model_view);

// One vertex of `object`: object-space position and normal -> RGBA. The RGB is clamped to
// [0, 1] when `clamp` (vertex shading, 8-bit output) and left unclamped otherwise (float
// output); alpha is the material's diffuse alpha.
glm::dvec4 reference_vertex_colour(const protocol::scene& scene, const protocol::object& object,
                                   glm::dvec3 object_position, glm::dvec3 object_normal,
                                   bool clamp = true);

// The same equation from an eye-space position P and an eye-space, not necessarily unit,
// normal N (fragment-mode checks, where the caller interpolates P and N itself). A zero or
// non-finite N gets only emission, global ambient and the lights' ambient terms.
glm::dvec4 reference_shade_eye(const protocol::scene& scene, const protocol::material& surface,
                               glm::dvec3 P, glm::dvec3 N, bool clamp = true);

// As above with the lights already in eye space (reference_lights(scene)), for callers that
// shade many points of one scene.
glm::dvec4 reference_shade_eye(const protocol::scene& scene,
                               std::span<const eye_space_light> lights,
                               const protocol::material& surface, glm::dvec3 P, glm::dvec3 N,
                               bool clamp = true);

// Which side of each of the equation's own discontinuities the point is on: for light k,
// bit 2k is N.L > 0 (the specular term switches on there, at full strength for a small
// shininess) and bit 2k+1 is inside the spot's cone (or no spot). Where neighbouring pixels
// differ, no tessellation can make the colour converge (docs/accuracy.md).
std::uint32_t reference_regime(std::span<const eye_space_light> lights, glm::dvec3 P, glm::dvec3 N);

// Quantization of docs/protocol.md section 8: round(clamp(c, 0, 1) * 255), halves rounded up.
// NaN (never produced here) gives 0.
std::uint8_t reference_channel(double c);

} // namespace halfway::test
