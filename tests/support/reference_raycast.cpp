#include "reference_raycast.hpp"

#include "reference_lighting.hpp"

#include <halfway/renderer/geometry/teapot_patches.hpp>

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
    int part = 0;         // raycast_image::part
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

// Newell's teapot, from the patch data alone (its own de Casteljau evaluation; nothing of
// renderer/): each patch cut into teapot_pieces^2 sub-patches whose control points' bounding
// boxes hold them (the convex hull property). A ray is tested against those boxes, and in each
// it enters, Newton's method on S(u, v) = o + t d from the sub-patch's centre finds the exact
// point to 1e-13, kept when (u, v) lies in the sub-patch; the nearest such point wins. A ray
// that only grazes a sub-patch may converge nowhere: that only happens on silhouettes, which
// the metrics count apart. The normal is dS/du x dS/dv, and at the collapsed edges (the knob's
// top, the base's centre, where dS/du = 0) its limit d2S/du dv x dS/dv.
constexpr int teapot_pieces = 8;

using net = std::array<std::array<glm::dvec3, 4>, 4>;

// The cubic with control points c on [0, 1], restricted to [a, b]: its control points there.
std::array<glm::dvec3, 4> restrict_cubic(std::array<glm::dvec3, 4> c, double a, double b) {
    const auto split_left = [](std::array<glm::dvec3, 4> p, double t) {
        // de Casteljau: the left part [0, t].
        const glm::dvec3 p01 = glm::mix(p[0], p[1], t), p12 = glm::mix(p[1], p[2], t),
                         p23 = glm::mix(p[2], p[3], t);
        const glm::dvec3 q0 = glm::mix(p01, p12, t), q1 = glm::mix(p12, p23, t);
        return std::array<glm::dvec3, 4>{p[0], p01, q0, glm::mix(q0, q1, t)};
    };
    std::array<glm::dvec3, 4> left = split_left(c, b);                        // [0, b]
    std::reverse(left.begin(), left.end());                                   // [b, 0] as [0, 1]
    std::array<glm::dvec3, 4> part = split_left(left, b > 0 ? 1 - a / b : 0); // [b, a]
    std::reverse(part.begin(), part.end());
    return part;
}

struct sub_patch {
    std::size_t patch = 0;
    double u0 = 0, u1 = 1, v0 = 0, v1 = 1;
    glm::dvec3 low{infinity}, high{-infinity};
};

struct teapot_model {
    std::vector<net> nets;
    std::vector<sub_patch> pieces;
};

// The bounding box of the sub-patch's own control points, which hold it.
void bound(const net& n, sub_patch& piece) {
    net rows{};
    for (int r = 0; r < 4; ++r) {
        rows[r] = restrict_cubic(n[r], piece.u0, piece.u1);
    }
    piece.low = glm::dvec3(infinity);
    piece.high = glm::dvec3(-infinity);
    for (int c = 0; c < 4; ++c) {
        const auto column =
            restrict_cubic({rows[0][c], rows[1][c], rows[2][c], rows[3][c]}, piece.v0, piece.v1);
        for (const glm::dvec3& point : column) {
            piece.low = glm::min(piece.low, point);
            piece.high = glm::max(piece.high, point);
        }
    }
    // Rounding of the restriction: pad by far more than it can be.
    piece.low -= glm::dvec3(1e-9);
    piece.high += glm::dvec3(1e-9);
}

const teapot_model& newell_teapot() {
    static const teapot_model model = [] {
        teapot_model m;
        namespace data = renderer::teapot_data;
        for (std::size_t p = 0; p < data::patch_count; ++p) {
            net n{};
            for (std::size_t k = 0; k < 16; ++k) {
                const auto& q = data::control_points[data::patches[p][k] - 1];
                n[k / 4][k % 4] = {q[0], q[1], q[2]};
            }
            m.nets.push_back(n);
            for (int a = 0; a < teapot_pieces; ++a) {
                for (int b = 0; b < teapot_pieces; ++b) {
                    sub_patch piece;
                    piece.patch = p;
                    piece.u0 = double(b) / teapot_pieces;
                    piece.u1 = double(b + 1) / teapot_pieces;
                    piece.v0 = double(a) / teapot_pieces;
                    piece.v1 = double(a + 1) / teapot_pieces;
                    bound(n, piece);
                    m.pieces.push_back(piece);
                }
            }
        }
        return m;
    }();
    return model;
}

// The ray's entry and exit of an axis-aligned box (slabs), or nothing.
std::optional<std::array<double, 2>> slab(glm::dvec3 low, glm::dvec3 high, glm::dvec3 o,
                                          glm::dvec3 d) {
    double enter = -infinity;
    double leave = infinity;
    for (int axis = 0; axis < 3; ++axis) {
        if (d[axis] == 0) {
            if (o[axis] < low[axis] || o[axis] > high[axis]) {
                return std::nullopt;
            }
            continue;
        }
        double t0 = (low[axis] - o[axis]) / d[axis];
        double t1 = (high[axis] - o[axis]) / d[axis];
        if (t0 > t1) {
            std::swap(t0, t1);
        }
        enter = std::max(enter, t0);
        leave = std::min(leave, t1);
    }
    if (enter > leave) {
        return std::nullopt;
    }
    return std::array{enter, leave};
}

// de Casteljau on a cubic: the point and the derivative at t.
std::array<glm::dvec3, 2> cubic_and_slope(const std::array<glm::dvec3, 4>& p, double t) {
    const glm::dvec3 p01 = glm::mix(p[0], p[1], t), p12 = glm::mix(p[1], p[2], t),
                     p23 = glm::mix(p[2], p[3], t);
    const glm::dvec3 q0 = glm::mix(p01, p12, t), q1 = glm::mix(p12, p23, t);
    return {glm::mix(q0, q1, t), 3.0 * (q1 - q0)};
}

struct patch_eval {
    glm::dvec3 point, du, dv, duv;
};

patch_eval evaluate_net(const net& n, double u, double v) {
    // Along u in each row (point and slope), then along v.
    std::array<glm::dvec3, 4> points{}, slopes{};
    for (int r = 0; r < 4; ++r) {
        const auto [point, slope] = cubic_and_slope(n[r], u);
        points[r] = point;
        slopes[r] = slope;
    }
    const auto [point, dv] = cubic_and_slope(points, v);
    const auto [du, duv] = cubic_and_slope(slopes, v);
    return {point, du, dv, duv};
}

glm::dvec3 teapot_normal(const patch_eval& e, double u, double v) {
    if (glm::length(e.du) <= 1e-9 * glm::length(e.dv)) {
        return (v < 0.5 ? 1.0 : -1.0) * glm::cross(e.duv, e.dv);
    }
    if (glm::length(e.dv) <= 1e-9 * glm::length(e.du)) {
        return (u < 0.5 ? 1.0 : -1.0) * glm::cross(e.du, e.duv);
    }
    return glm::cross(e.du, e.dv);
}

// The teapot's object space (docs/geometry.md): size / 3.15 (x - 0.217, z - 1.575, -y) of
// Newell's frame; the ray goes to Newell's frame, where t is the same parameter.
std::optional<hit> hit_teapot(const protocol::teapot& s, glm::dvec3 o, glm::dvec3 d, double t_min) {
    const double scale = s.size / 3.15;
    const glm::dvec3 centre(0.217, 0, 1.575);
    const glm::dvec3 on = glm::dvec3(o.x, -o.z, o.y) / scale + centre;
    const glm::dvec3 dn = glm::dvec3(d.x, -d.z, d.y) / scale;
    const teapot_model& model = newell_teapot();
    std::optional<hit> best;
    double best_u = 0, best_v = 0;
    std::size_t best_patch = 0;
    // Newton's method in one sub-patch from its centre; where it finds nothing (a grazing ray,
    // or the ill-conditioned neighbourhood of a collapsed edge, where dS/du ~ v), the sub-patch
    // is cut in four and each quarter tried again, down to 1/256 of a patch.
    const auto search = [&](const auto& self, std::size_t patch, const sub_patch& piece,
                            int depth) -> void {
        const auto span = slab(piece.low, piece.high, on, dn);
        if (!span || (*span)[1] <= t_min || (best && (*span)[0] >= best->t)) {
            return;
        }
        const net& n = model.nets[patch];
        const double width_u = piece.u1 - piece.u0;
        const double width_v = piece.v1 - piece.v0;
        double u = 0.5 * (piece.u0 + piece.u1);
        double v = 0.5 * (piece.v0 + piece.v1);
        double t = std::max(0.5 * ((*span)[0] + (*span)[1]), t_min);
        bool converged = false;
        for (int iteration = 0; iteration < 40; ++iteration) {
            const patch_eval e = evaluate_net(n, u, v);
            const glm::dvec3 f = e.point - (on + t * dn);
            if (glm::length(f) <= 1e-13) {
                converged = true;
                break;
            }
            // On a collapsed edge dS/du is 0 and the Jacobian singular (a ray straight through
            // the knob's top): there dS/du ~ (v - v_edge) d2S/du dv stands in for it.
            glm::dvec3 du = e.du;
            if (glm::length(du) <= 1e-9 * glm::length(e.dv)) {
                du = e.duv * (v < 0.5 ? std::max(v, 1e-9) : -std::max(1 - v, 1e-9));
            }
            const glm::dmat3 jacobian(du, e.dv, -dn);
            const double det = glm::determinant(jacobian);
            if (det == 0 || !std::isfinite(det)) {
                break;
            }
            const glm::dvec3 step = glm::inverse(jacobian) * -f;
            u = std::clamp(u + step.x, std::max(0.0, piece.u0 - width_u / 2),
                           std::min(1.0, piece.u1 + width_u / 2));
            v = std::clamp(v + step.y, std::max(0.0, piece.v0 - width_v / 2),
                           std::min(1.0, piece.v1 + width_v / 2));
            t += step.z;
        }
        constexpr double slack = 1e-12;
        const bool inside = converged && u >= piece.u0 - slack && u <= piece.u1 + slack &&
                            v >= piece.v0 - slack && v <= piece.v1 + slack;
        if (inside) {
            if (t > t_min && (!best || t < best->t)) {
                best = hit{t, o + t * d, glm::dvec3(0)};
                best_u = u;
                best_v = v;
                best_patch = patch;
            }
            return;
        }
        if (depth >= 5) {
            return;
        }
        for (int k = 0; k < 4; ++k) {
            sub_patch quarter;
            quarter.u0 = k % 2 == 0 ? piece.u0 : piece.u0 + width_u / 2;
            quarter.u1 = k % 2 == 0 ? piece.u0 + width_u / 2 : piece.u1;
            quarter.v0 = k < 2 ? piece.v0 : piece.v0 + width_v / 2;
            quarter.v1 = k < 2 ? piece.v0 + width_v / 2 : piece.v1;
            bound(n, quarter);
            self(self, patch, quarter, depth + 1);
        }
    };
    for (const sub_patch& piece : model.pieces) {
        search(search, piece.patch, piece, 0);
    }
    if (best) {
        const glm::dvec3 nn =
            teapot_normal(evaluate_net(model.nets[best_patch], best_u, best_v), best_u, best_v);
        best->normal = glm::dvec3(nn.x, nn.z, -nn.y); // back to object space (a rotation)
        best->part = best_patch < 12 || best_patch >= 28 ? 0
                     : best_patch < 16                   ? 1
                     : best_patch < 20                   ? 2
                                                         : 3;
    }
    return best;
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
                              std::holds_alternative<protocol::torus>(object.shape) ||
                              std::holds_alternative<protocol::teapot>(object.shape);
        if (!analytic) {
            return std::string(
                "the ray caster knows spheres, planes, boxes, tori and teapots only");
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
    out.part.assign(pixels, 0);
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
                        } else if constexpr (std::is_same_v<shape_type, protocol::teapot>) {
                            return hit_teapot(shape, o, d, t_near);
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
                out.part[at] = found->part;
                out.depth[at] = depth;
                out.regime[at] = reference_regime(lights, eye_point, eye_normal);
            }
        }
    }
    return out;
}

} // namespace halfway::test
