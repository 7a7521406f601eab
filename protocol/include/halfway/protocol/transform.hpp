#pragma once

#include <glm/glm.hpp>

#include <optional>
#include <span>
#include <variant>

namespace halfway::protocol {

struct translate_step {
    glm::dvec3 offset;
};
struct rotate_step {
    double angle_degrees;
    glm::dvec3 axis; // non-zero; normalized by rotation_degrees()
};
struct scale_step {
    glm::dvec3 factors;
};
using transform_step = std::variant<translate_step, rotate_step, scale_step>;

// M = T1 * T2 * ... in double precision, like successive glTranslate / glRotate / glScale
// calls: the first step is the outermost.
glm::dmat4 compose(std::span<const transform_step> steps);

// The rotation matrix of glRotate(angle, axis). Exact (entries 0 and +-1) at multiples of
// 90 degrees, where sin and cos of a radian argument would leave 6e-17 residues.
glm::dmat4 rotation_degrees(double angle_degrees, glm::dvec3 axis);

// v / |v|, computed on v scaled by its largest component first, so that directions as short as
// 1e-300 or as long as 1e300 normalize without underflow or overflow; nullopt for a zero vector.
// Every "non-zero direction" rule of the scene format means: this returns a value.
std::optional<glm::dvec3> unit_direction(glm::dvec3 v);

// sin and cos of an angle in degrees, reduced in degrees first so that multiples of 90 are
// exact and large angles lose no precision to a radian conversion.
glm::dvec2 sin_cos_degrees(double angle_degrees);

} // namespace halfway::protocol
