#include <halfway/protocol/transform.hpp>

#include <glm/gtc/constants.hpp>

#include <algorithm>
#include <cmath>

namespace halfway::protocol {

glm::dvec2 sin_cos_degrees(double angle_degrees) {
    // fmod is exact; so is the subtraction of the nearest multiple of 90 (Sterbenz), which
    // leaves |remainder| <= 45 for the one inexact step, the conversion to radians.
    double reduced = std::fmod(angle_degrees, 360.0);
    if (reduced < 0) {
        reduced += 360.0;
    }
    const double quadrant = std::nearbyint(reduced / 90.0);
    const double remainder = reduced - 90.0 * quadrant;
    const double radians = remainder * (glm::pi<double>() / 180.0);
    const double s = remainder == 0 ? 0.0 : std::sin(radians);
    const double c = remainder == 0 ? 1.0 : std::cos(radians);
    switch (static_cast<int>(quadrant) % 4) {
    case 0:
        return {s, c};
    case 1:
        return {c, -s};
    case 2:
        return {-s, -c};
    default:
        return {-c, s};
    }
}

std::optional<glm::dvec3> unit_direction(glm::dvec3 v) {
    const double largest = std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)});
    if (!(largest > 0) || !std::isfinite(largest)) {
        return std::nullopt;
    }
    const glm::dvec3 scaled = v / largest;
    return scaled / std::sqrt(glm::dot(scaled, scaled));
}

glm::dmat4 rotation_degrees(double angle_degrees, glm::dvec3 axis) {
    const auto unit_axis = unit_direction(axis);
    if (!unit_axis) {
        return glm::dmat4(1.0); // a parsed scene never has a zero axis; stay NaN-free anyway
    }
    const glm::dvec3 a = *unit_axis;
    const glm::dvec2 sc = sin_cos_degrees(angle_degrees);
    const double s = sc.x;
    const double c = sc.y;
    const double t = 1.0 - c;
    // The glRotate matrix, column-major: column k is the image of basis vector k.
    glm::dmat4 m(1.0);
    m[0] = {t * a.x * a.x + c, t * a.x * a.y + s * a.z, t * a.x * a.z - s * a.y, 0};
    m[1] = {t * a.x * a.y - s * a.z, t * a.y * a.y + c, t * a.y * a.z + s * a.x, 0};
    m[2] = {t * a.x * a.z + s * a.y, t * a.y * a.z - s * a.x, t * a.z * a.z + c, 0};
    return m;
}

glm::dmat4 compose(std::span<const transform_step> steps) {
    glm::dmat4 model(1.0);
    for (const auto& step : steps) {
        if (const auto* move = std::get_if<translate_step>(&step)) {
            glm::dmat4 t(1.0);
            t[3] = glm::dvec4(move->offset, 1.0);
            model = model * t;
        } else if (const auto* turn = std::get_if<rotate_step>(&step)) {
            model = model * rotation_degrees(turn->angle_degrees, turn->axis);
        } else {
            const auto& stretch = std::get<scale_step>(step);
            glm::dmat4 s(1.0);
            s[0][0] = stretch.factors.x;
            s[1][1] = stretch.factors.y;
            s[2][2] = stretch.factors.z;
            model = model * s;
        }
    }
    return model;
}

} // namespace halfway::protocol
