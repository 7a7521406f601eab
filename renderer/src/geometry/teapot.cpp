#include <halfway/renderer/geometry/teapot.hpp>
#include <halfway/renderer/geometry/teapot_patches.hpp>

#include <algorithm>
#include <cmath>

namespace halfway::renderer::teapot {

namespace {

std::array<control_net, renderer::teapot_data::patch_count> make_nets() {
    std::array<control_net, renderer::teapot_data::patch_count> nets{};
    for (std::size_t p = 0; p < nets.size(); ++p) {
        for (std::size_t k = 0; k < 16; ++k) {
            const auto& point =
                renderer::teapot_data::control_points[renderer::teapot_data::patches[p][k] - 1];
            nets[p][k / 4][k % 4] = glm::dvec3(point[0], point[1], point[2]);
        }
    }
    return nets;
}

const std::array<control_net, renderer::teapot_data::patch_count>& nets() {
    static const auto all = make_nets();
    return all;
}

// The cubic Bernstein polynomials and their derivatives at t. 1 - t is passed in so that a
// caller stepping k / n can give (n - k) / n, exact, instead of 1 - k / n.
struct bernstein {
    std::array<double, 4> value;
    std::array<double, 4> slope;
};

bernstein basis(double t, double s) {
    return {{s * s * s, 3 * t * s * s, 3 * t * t * s, t * t * t},
            {-3 * s * s, 3 * s * s - 6 * t * s, 6 * t * s - 3 * t * t, 3 * t * t}};
}

} // namespace

const control_net& patch(std::size_t index) {
    return nets().at(index);
}

patch_derivatives derivatives(std::size_t patch_index, double u, double v) {
    const control_net& net = patch(patch_index);
    const bernstein bu = basis(u, 1 - u);
    const bernstein bv = basis(v, 1 - v);
    patch_derivatives d{};
    for (std::size_t r = 0; r < 4; ++r) {
        for (std::size_t c = 0; c < 4; ++c) {
            const glm::dvec3& p = net[r][c];
            d.position += bu.value[c] * bv.value[r] * p;
            d.du += bu.slope[c] * bv.value[r] * p;
            d.dv += bu.value[c] * bv.slope[r] * p;
            d.duv += bu.slope[c] * bv.slope[r] * p;
        }
    }
    return d;
}

glm::dvec3 normal(const patch_derivatives& d, double u, double v) {
    // A derivative this much shorter than the other is a collapsed edge's zero plus rounding.
    constexpr double collapsed = 1e-9;
    const double du = glm::length(d.du);
    const double dv = glm::length(d.dv);
    glm::dvec3 n;
    if (du <= collapsed * dv) {
        // dS/du ~ (v - v_edge) d2S/du dv near the collapsed edge v_edge (0 or 1).
        n = (v < 0.5 ? 1.0 : -1.0) * glm::cross(d.duv, d.dv);
    } else if (dv <= collapsed * du) {
        n = (u < 0.5 ? 1.0 : -1.0) * glm::cross(d.du, d.duv);
    } else {
        n = glm::cross(d.du, d.dv);
    }
    const double length = glm::length(n);
    if (!(length > 0) || !std::isfinite(length)) {
        // Not met on Newell's patches (a test samples them all); a defined answer regardless.
        return glm::dvec3(0, 0, v < 0.5 ? 1 : -1);
    }
    return n / length;
}

surface_point evaluate(std::size_t patch_index, double u, double v) {
    const patch_derivatives d = derivatives(patch_index, u, v);
    return {d.position, normal(d, u, v)};
}

glm::dvec3 to_object_space(glm::dvec3 newell, double size) {
    const glm::dvec3 p = (newell - newell_box_centre) * (size / newell_height);
    return {p.x, p.z, -p.y};
}

glm::dvec3 normal_to_object_space(glm::dvec3 newell) {
    return {newell.x, newell.z, -newell.y};
}

double newell_bounding_radius() {
    static const double radius = [] {
        double r = 0;
        for (const auto& point : renderer::teapot_data::control_points) {
            r = std::max(r,
                         glm::length(glm::dvec3(point[0], point[1], point[2]) - newell_box_centre));
        }
        return r;
    }();
    return radius;
}

} // namespace halfway::renderer::teapot
