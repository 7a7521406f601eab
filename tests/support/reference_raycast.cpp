#include "reference_raycast.hpp"

#include "reference_lighting.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

namespace halfway::test {

namespace {

constexpr double infinity = std::numeric_limits<double>::infinity();

struct hit {
    double t = infinity;  // along the object-space ray, whose direction is not unit
    glm::dvec3 point{0};  // object space
    glm::dvec3 normal{0}; // object space, outward, not necessarily unit
};

// Both roots of a t^2 + b t + c = 0 without cancellation (Numerical Recipes 5.6); none when
// the discriminant is negative.
std::optional<std::array<double, 2>> solve_quadratic(double a, double b, double c) {
    const double discriminant = b * b - 4 * a * c;
    if (discriminant < 0 || a == 0) {
        return std::nullopt;
    }
    const double q = -0.5 * (b + std::copysign(std::sqrt(discriminant), b));
    double t0 = q / a;
    double t1 = q != 0 ? c / q : t0;
    if (t0 > t1) {
        std::swap(t0, t1);
    }
    return std::array{t0, t1};
}

// The nearest root > t_min of the ray with a sphere around the origin.
std::optional<hit> hit_sphere(const protocol::sphere& s, glm::dvec3 o, glm::dvec3 d, double t_min) {
    const auto roots =
        solve_quadratic(glm::dot(d, d), 2 * glm::dot(o, d), glm::dot(o, o) - s.radius * s.radius);
    if (!roots) {
        return std::nullopt;
    }
    for (const double t : *roots) {
        if (t > t_min) {
            const glm::dvec3 p = o + t * d;
            return hit{t, p, p};
        }
    }
    return std::nullopt;
}

std::optional<hit> hit_plane(const protocol::plane& s, glm::dvec3 o, glm::dvec3 d, double t_min) {
    if (d.y == 0) {
        return std::nullopt;
    }
    const double t = -o.y / d.y;
    if (!(t > t_min)) {
        return std::nullopt;
    }
    glm::dvec3 p = o + t * d;
    p.y = 0;
    if (std::abs(p.x) > s.size.x / 2 || std::abs(p.z) > s.size.y / 2) {
        return std::nullopt;
    }
    return hit{t, p, {0, 1, 0}};
}

// Slabs (Kay and Kajiya); the normal is the axis of the face entered.
std::optional<hit> hit_box(const protocol::box& s, glm::dvec3 o, glm::dvec3 d, double t_min) {
    double t_near = -infinity;
    double t_far = infinity;
    int near_axis = -1;
    int far_axis = -1;
    for (int axis = 0; axis < 3; ++axis) {
        const double half = s.size[axis] / 2;
        if (d[axis] == 0) {
            if (std::abs(o[axis]) > half) {
                return std::nullopt;
            }
            continue;
        }
        double t0 = (-half - o[axis]) / d[axis];
        double t1 = (half - o[axis]) / d[axis];
        if (t0 > t1) {
            std::swap(t0, t1);
        }
        if (t0 > t_near) {
            t_near = t0;
            near_axis = axis;
        }
        if (t1 < t_far) {
            t_far = t1;
            far_axis = axis;
        }
    }
    if (t_near > t_far) {
        return std::nullopt;
    }
    const auto face = [&](double t, int axis) {
        hit h{t, o + t * d, {0, 0, 0}};
        h.normal[axis] = h.point[axis] > 0 ? 1 : -1;
        return h;
    };
    if (t_near > t_min && near_axis >= 0) {
        return face(t_near, near_axis);
    }
    if (t_far > t_min && far_axis >= 0) {
        return face(t_far, far_axis); // from inside: the far face, its outward normal
    }
    return std::nullopt;
}

// The torus (|p_xz| - R)^2 + y^2 = r^2, as the quartic F(p) = (|p|^2 + R^2 - r^2)^2 -
// 4 R^2 |p_xz|^2 along the ray: sign changes found on a fine grid inside the bounding sphere,
// then bisected to the last bit. A tangent ray (a double root, no sign change) is a miss: it
// only happens on silhouettes, which the error metrics measure separately.
std::optional<hit> hit_torus(const protocol::torus& s, glm::dvec3 o, glm::dvec3 d, double t_min) {
    const double big = s.major_radius;
    const double small = s.minor_radius;
    const auto bound = solve_quadratic(glm::dot(d, d), 2 * glm::dot(o, d),
                                       glm::dot(o, o) - (big + small) * (big + small));
    if (!bound) {
        return std::nullopt;
    }
    const auto implicit = [&](double t) {
        const glm::dvec3 p = o + t * d;
        const double k = glm::dot(p, p) + big * big - small * small;
        return k * k - 4 * big * big * (p.x * p.x + p.z * p.z);
    };
    const double start = std::max((*bound)[0], t_min);
    const double end = (*bound)[1];
    if (!(end > start)) {
        return std::nullopt;
    }
    constexpr int steps = 2048;
    double t_previous = start;
    double f_previous = implicit(start);
    for (int i = 1; i <= steps; ++i) {
        const double t = start + (end - start) * i / steps;
        const double f = implicit(t);
        if ((f_previous > 0) != (f > 0) || f == 0) {
            double low = t_previous;
            double high = t;
            const bool low_positive = f_previous > 0;
            for (int k = 0; k < 200 && low < high; ++k) {
                const double mid = 0.5 * (low + high);
                if (mid <= low || mid >= high) {
                    break;
                }
                ((implicit(mid) > 0) == low_positive ? low : high) = mid;
            }
            const double root = 0.5 * (low + high);
            const glm::dvec3 p = o + root * d;
            const double ring = std::hypot(p.x, p.z);
            const glm::dvec3 centre =
                ring > 0 ? glm::dvec3(p.x / ring * big, 0, p.z / ring * big) : glm::dvec3(0);
            return hit{root, p, p - centre};
        }
        t_previous = t;
        f_previous = f;
    }
    return std::nullopt;
}

struct prepared_object {
    const protocol::object* source = nullptr;
    glm::dmat4 model_view{1.0};
    glm::dmat4 inverse{1.0};
    glm::dmat3 normal_matrix{1.0};
};

} // namespace

eye_ray reference_pixel_ray(const protocol::scene& scene, std::uint32_t x, std::uint32_t y) {
    const auto& camera = scene.view;
    const double width = scene.image.width;
    const double height = scene.image.height;
    // Pixel centres in [0, 1] across the image, y up.
    const double u = (x + 0.5) / width;
    const double v = 1 - (y + 0.5) / height;
    if (camera.projection == protocol::projection_kind::orthographic) {
        return {{camera.left + (camera.right - camera.left) * u,
                 camera.bottom + (camera.top - camera.bottom) * v, 0},
                {0, 0, -1}};
    }
    const double half_height = std::tan(camera.fovy * std::numbers::pi / 360);
    const double half_width = half_height * width / height;
    const glm::dvec3 direction{(2 * u - 1) * half_width, (2 * v - 1) * half_height, -1};
    return {{0, 0, 0}, glm::normalize(direction)};
}

std::variant<raycast_image, std::string> reference_raycast(const protocol::scene& scene,
                                                           bool clamp) {
    const glm::dmat4 view = reference_view(scene.view);
    const auto lights = reference_lights(scene);
    std::vector<prepared_object> objects;
    for (const auto& object : scene.objects) {
        const bool analytic = std::holds_alternative<protocol::sphere>(object.shape) ||
                              std::holds_alternative<protocol::plane>(object.shape) ||
                              std::holds_alternative<protocol::box>(object.shape) ||
                              std::holds_alternative<protocol::torus>(object.shape);
        if (!analytic) {
            return std::string("the ray caster knows spheres, planes, boxes and tori only");
        }
        if (object.surface.diffuse.a < 1) {
            return std::string("the ray caster knows opaque materials only");
        }
        prepared_object prepared;
        prepared.source = &object;
        prepared.model_view = view * object.model;
        const glm::dmat3 linear(prepared.model_view);
        const glm::dvec3 c0 = linear[0], c1 = linear[1], c2 = linear[2];
        if (std::abs(glm::determinant(linear)) <=
            1e-12 * glm::length(c0) * glm::length(c1) * glm::length(c2)) {
            return std::string("a singular transform has no exact surface to ray cast");
        }
        prepared.inverse = glm::inverse(prepared.model_view);
        prepared.normal_matrix = reference_normal_matrix(linear);
        objects.push_back(prepared);
    }

    raycast_image out;
    out.width = scene.image.width;
    out.height = scene.image.height;
    const std::size_t pixels = std::size_t{out.width} * out.height;
    out.colour.assign(pixels, scene.image.background);
    out.covered.assign(pixels, 0);
    out.object.assign(pixels, -1);
    out.depth.assign(pixels, 0);
    out.regime.assign(pixels, 0);
    for (std::uint32_t y = 0; y < out.height; ++y) {
        for (std::uint32_t x = 0; x < out.width; ++x) {
            const eye_ray ray = reference_pixel_ray(scene, x, y);
            double nearest_depth = infinity;
            for (std::size_t i = 0; i < objects.size(); ++i) {
                const auto& object = objects[i];
                // The ray in object space; t is the same parameter in both spaces.
                const glm::dvec3 o = glm::dvec3(object.inverse * glm::dvec4(ray.origin, 1));
                const glm::dvec3 d = glm::dvec3(object.inverse * glm::dvec4(ray.direction, 0));
                // Only what lies between near and far is drawn; the depth of eye-space
                // point origin + t direction is -(origin.z + t direction.z).
                const double t_near = (scene.view.near_plane + ray.origin.z) / -ray.direction.z;
                const double t_far = (scene.view.far_plane + ray.origin.z) / -ray.direction.z;
                std::optional<hit> found = std::visit(
                    [&](const auto& shape) -> std::optional<hit> {
                        using shape_type = std::decay_t<decltype(shape)>;
                        if constexpr (std::is_same_v<shape_type, protocol::sphere>) {
                            return hit_sphere(shape, o, d, t_near);
                        } else if constexpr (std::is_same_v<shape_type, protocol::plane>) {
                            return hit_plane(shape, o, d, t_near);
                        } else if constexpr (std::is_same_v<shape_type, protocol::box>) {
                            return hit_box(shape, o, d, t_near);
                        } else if constexpr (std::is_same_v<shape_type, protocol::torus>) {
                            return hit_torus(shape, o, d, t_near);
                        } else {
                            return std::nullopt;
                        }
                    },
                    object.source->shape);
                if (!found || found->t > t_far) {
                    continue;
                }
                const glm::dvec3 eye_point =
                    glm::dvec3(object.model_view * glm::dvec4(found->point, 1));
                const double depth = -eye_point.z;
                if (depth >= nearest_depth) {
                    continue;
                }
                nearest_depth = depth;
                const glm::dvec3 eye_normal = object.normal_matrix * found->normal;
                const std::size_t at = out.index(x, y);
                out.colour[at] = reference_shade_eye(scene, lights, object.source->surface,
                                                     eye_point, eye_normal, clamp);
                out.covered[at] = 1;
                out.object[at] = static_cast<int>(i);
                out.depth[at] = depth;
                out.regime[at] = reference_regime(lights, eye_point, eye_normal);
            }
        }
    }
    return out;
}

} // namespace halfway::test
