#include "reference_lighting.hpp"

#include <halfway/protocol/transform.hpp>

#include <glm/ext/matrix_transform.hpp>

#include <algorithm>
#include <cmath>

// Why the thresholds are what they are:
//
// - Singular normal matrix: |det| <= 1e-12 * |c0| |c1| |c2|. By Hadamard's inequality the ratio
//   |det| / (|c0| |c1| |c2|) lies in [0, 1] and does not depend on the matrix's overall scale.
//   Its rounding noise, for a 3x3 that is singular in exact arithmetic but was composed in double
//   (view * model, sin / cos of rotations), is a few units of 2^-52, about 1e-15: below that the
//   determinant's sign is noise, and the inverse transpose would flip normals at random. 1e-12
//   keeps a factor of about 1000 above that noise and is still a flattening no one models on
//   purpose. The direction of the inverse transpose is sign(det) * cofactor, so the choice only
//   matters for the sign when det < 0. The ratio does not change when one column is scaled, so
//   a merely short column (scale (-1e-13, 1, 1)) is not singular: its determinant's sign is
//   exact and it mirrors like any mirror; only nearly dependent columns are.
// - Light at the point: |Lpos - P| < 1e-12 * max(|P|, 1). Lpos and P each carry a rounding error
//   of about 1e-16 of their magnitude after the view and model transforms; a difference within a
//   few thousand of those units has no meaningful direction. Below magnitude 1 it is an absolute
//   1e-12.
// - L + V: |L + V| < 1e-12. Both are unit vectors with component errors near 1e-16; a sum that
//   short has the direction of the rounding, not of the halfway vector.

namespace halfway::test {
namespace {

bool all_finite(glm::dvec3 v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

double largest_component(glm::dvec3 v) {
    return std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)});
}

// |v| without overflow or underflow in the squares: computed on v scaled by its largest component.
double length_of(glm::dvec3 v) {
    const double largest = largest_component(v);
    if (!(largest > 0) || !std::isfinite(largest)) {
        return largest; // 0, or inf / NaN for a non-finite v
    }
    const glm::dvec3 scaled = v / largest;
    return largest * std::sqrt(glm::dot(scaled, scaled));
}

// v / |v|; nullopt for a zero or non-finite v.
std::optional<glm::dvec3> unit(glm::dvec3 v) {
    if (!all_finite(v)) {
        return std::nullopt;
    }
    const double largest = largest_component(v);
    if (!(largest > 0)) {
        return std::nullopt;
    }
    const glm::dvec3 scaled = v / largest;
    return scaled / std::sqrt(glm::dot(scaled, scaled));
}

// x^y for x >= 0 with 0^0 = 1 (std::pow already does; said here because the protocol says it).
double power(double x, double y) {
    if (y == 0) {
        return 1;
    }
    return std::pow(x, y);
}

glm::dvec3 rgb(const protocol::rgba& c) {
    return glm::dvec3(c);
}

// The attenuation denominator is kc + kl d + kq d^2 > 0 in every case but kc == 0 with the light
// at the point (d == 0): floor it so that the factor stays finite (1e300) instead of infinite.
constexpr double min_attenuation_denominator = 1e-300;

} // namespace

glm::dmat4 reference_view(const protocol::camera& view) {
    return glm::lookAtRH(view.eye, view.at, view.up);
}

std::vector<eye_space_light> reference_lights(const protocol::scene& scene) {
    const glm::dmat4 view = reference_view(scene.view);
    std::vector<eye_space_light> result;
    result.reserve(scene.lights.size());
    for (const protocol::light& light : scene.lights) {
        eye_space_light out;
        out.source = &light;
        out.directional = light.is_directional();
        out.ambient = light.ambient;
        out.diffuse = light.diffuse;
        out.specular = light.specular;
        out.attenuation = light.attenuation;
        const bool world = light.frame == protocol::light_frame::world;
        out.position = world ? view * light.position : light.position;
        if (light.spot && light.spot->cutoff != 180) {
            const glm::dvec3 direction =
                world ? glm::dmat3(view) * light.spot->direction : light.spot->direction;
            out.spot_direction = unit(direction); // a zero direction (never parsed): no spot
            out.spot_cos_cutoff = protocol::sin_cos_degrees(light.spot->cutoff).y;
            out.spot_exponent = light.spot->exponent;
        }
        result.push_back(out);
    }
    return result;
}

glm::dmat3 reference_normal_matrix(const glm::dmat3& model_view) {
    double largest = 0;
    for (int column = 0; column < 3; ++column) {
        largest = std::max(largest, largest_component(model_view[column]));
    }
    if (!(largest > 0) || !std::isfinite(largest)) {
        return glm::dmat3(0.0); // a zero (or broken) matrix: every normal becomes zero
    }
    // Scale by a power of two near 1 / largest: exact, it keeps the products below from
    // overflowing or underflowing, and it changes the result by a positive factor only.
    const glm::dmat3 m = model_view * std::ldexp(1.0, -std::ilogb(largest));
    const glm::dvec3 c0 = m[0];
    const glm::dvec3 c1 = m[1];
    const glm::dvec3 c2 = m[2];
    const double det = glm::dot(c0, glm::cross(c1, c2));
    const double bound = length_of(c0) * length_of(c1) * length_of(c2);
    if (!(std::abs(det) > reference_singular_threshold * bound)) {
        // The cofactor matrix: for an invertible m it is det(m) * inverse(m)^T, whose columns
        // are these cross products of m's columns.
        return glm::dmat3(glm::cross(c1, c2), glm::cross(c2, c0), glm::cross(c0, c1));
    }
    return glm::transpose(glm::inverse(m));
}

glm::dvec4 reference_vertex_colour(const protocol::scene& scene, const protocol::object& object,
                                   glm::dvec3 object_position, glm::dvec3 object_normal,
                                   bool clamp) {
    const glm::dmat4 model_view = reference_view(scene.view) * object.model;
    const glm::dvec3 P = glm::dvec3(model_view * glm::dvec4(object_position, 1.0));
    const glm::dvec3 N = reference_normal_matrix(glm::dmat3(model_view)) * object_normal;
    return reference_shade_eye(scene, object.surface, P, N, clamp);
}

glm::dvec4 reference_shade_eye(const protocol::scene& scene, const protocol::material& surface,
                               glm::dvec3 P, glm::dvec3 N, bool clamp) {
    const std::vector<eye_space_light> lights = reference_lights(scene);
    return reference_shade_eye(scene, lights, surface, P, N, clamp);
}

namespace {

// L and the attenuation of one light at P. L = N for a light at the point (zero when N is zero
// too).
glm::dvec3 direction_to_light(const eye_space_light& light, glm::dvec3 P,
                              const std::optional<glm::dvec3>& N, double& att) {
    const glm::dvec3 fallback = N.value_or(glm::dvec3(0));
    att = 1;
    if (light.directional) {
        return unit(glm::dvec3(light.position)).value_or(fallback);
    }
    const glm::dvec3 to_light = glm::dvec3(light.position) / light.position.w - P;
    const double d = length_of(to_light);
    glm::dvec3 L = fallback;
    if (!(d < reference_light_at_point_threshold * std::max(length_of(P), 1.0))) {
        L = unit(to_light).value_or(fallback);
    }
    const double kc = light.attenuation.x;
    const double kl = light.attenuation.y;
    const double kq = light.attenuation.z;
    const double denominator = kc + kl * d + (kq * d) * d;
    att = 1 / std::max(denominator, min_attenuation_denominator);
    return L;
}

} // namespace

std::uint32_t reference_regime(std::span<const eye_space_light> lights, glm::dvec3 P,
                               glm::dvec3 N_in) {
    const std::optional<glm::dvec3> N = unit(N_in);
    std::uint32_t regime = 0;
    for (std::size_t k = 0; k < lights.size() && k < 16; ++k) {
        double att = 1;
        const glm::dvec3 L = direction_to_light(lights[k], P, N, att);
        if (N && glm::dot(*N, L) > 0) {
            regime |= 1u << (2 * k);
        }
        if (!lights[k].spot_direction ||
            -glm::dot(L, *lights[k].spot_direction) >= lights[k].spot_cos_cutoff) {
            regime |= 1u << (2 * k + 1);
        }
    }
    return regime;
}

glm::dvec4 reference_shade_eye(const protocol::scene& scene,
                               std::span<const eye_space_light> lights,
                               const protocol::material& surface, glm::dvec3 P, glm::dvec3 N_in,
                               bool clamp) {
    const glm::dvec3 k_a = rgb(surface.ambient);
    const glm::dvec3 k_d = rgb(surface.diffuse);
    const glm::dvec3 k_s = rgb(surface.specular);

    // N: normalized; absent when zero or non-finite (then only emission and ambient terms).
    const std::optional<glm::dvec3> N = unit(N_in);

    // V: towards the eye with perspective (the point at the eye itself: +z), +z orthographic.
    const glm::dvec3 V = scene.view.projection == protocol::projection_kind::perspective
                             ? unit(-P).value_or(glm::dvec3(0, 0, 1))
                             : glm::dvec3(0, 0, 1);

    glm::dvec3 color = rgb(surface.emission) + rgb(scene.ambient) * k_a;

    for (const eye_space_light& light : lights) {
        double att = 1;
        const glm::dvec3 L = direction_to_light(light, P, N, att);

        // The spot factor: max(-L.S, 0)^exponent inside the cone (-L.S >= cos(cutoff)), else 0.
        double spot = 1;
        if (light.spot_direction) {
            const double cos_angle = -glm::dot(L, *light.spot_direction);
            spot = cos_angle >= light.spot_cos_cutoff
                       ? power(std::max(cos_angle, 0.0), light.spot_exponent)
                       : 0.0;
        }

        const glm::dvec3 ambient = rgb(light.ambient) * k_a;
        if (!N) {
            color += att * spot * ambient;
            continue;
        }

        const double n_dot_l = glm::dot(*N, L);
        const glm::dvec3 diffuse = std::max(n_dot_l, 0.0) * (rgb(light.diffuse) * k_d);

        double spec = 0;
        if (n_dot_l > 0) {
            if (scene.model == protocol::lighting_model::blinn_phong) {
                const glm::dvec3 sum = L + V;
                const double sum_length = length_of(sum);
                if (sum_length >= reference_halfway_threshold) {
                    const glm::dvec3 H = sum / sum_length;
                    spec = power(std::max(glm::dot(*N, H), 0.0), surface.shininess);
                }
            } else {
                const glm::dvec3 R = 2 * n_dot_l * *N - L;
                spec = power(std::max(glm::dot(R, V), 0.0), surface.shininess);
            }
        }
        const glm::dvec3 specular = spec * (rgb(light.specular) * k_s);

        color += att * spot * (ambient + diffuse + specular);
    }

    if (clamp) {
        color = glm::clamp(color, 0.0, 1.0);
    }
    return glm::dvec4(color, surface.diffuse.a);
}

std::uint8_t reference_channel(double c) {
    if (!(c > 0)) {
        return 0; // negative, zero or NaN
    }
    if (c >= 1) {
        return 255;
    }
    return static_cast<std::uint8_t>(std::round(c * 255)); // c * 255 >= 0: halves go up
}

} // namespace halfway::test
