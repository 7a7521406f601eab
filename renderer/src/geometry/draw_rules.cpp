#include <halfway/renderer/geometry/draw_rules.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <variant>

namespace halfway::renderer {

namespace {

// The least |det M| / max(|m_i|)^3 (1 for a rotation, 0 for a singular matrix, the same at any
// uniform scale) at which an object still counts as solid: a 1000:1 squash is far past any
// object a scene means to be thick, and a flatter one keeps its back faces and depth test.
constexpr double min_solid_ratio = 1e-3;

// The margin inside the near and far planes, as a fraction of their distance.
constexpr double depth_range_margin = 1e-4;

bool is_opaque(const protocol::object& object) {
    return object.surface.diffuse.a == 1;
}

} // namespace

bool is_closed_outward(const protocol::mesh& shape) {
    if (const auto* c = std::get_if<protocol::cylinder>(&shape)) {
        return c->caps;
    }
    if (const auto* k = std::get_if<protocol::cone>(&shape)) {
        return k->cap;
    }
    if (const auto* t = std::get_if<protocol::torus>(&shape)) {
        // A spindle or horn torus (the tube as wide as the hole or wider) passes through its own
        // axis, and where it does its surface is turned inside out: back faces show there.
        return t->minor_radius < t->major_radius;
    }
    return std::holds_alternative<protocol::sphere>(shape) ||
           std::holds_alternative<protocol::box>(shape);
}

bool is_convex_solid(const protocol::mesh& shape) {
    return is_closed_outward(shape) && !std::holds_alternative<protocol::torus>(shape);
}

object_draw plan_object_draw(const protocol::object& object, glm::dvec3 box_centre,
                             glm::dvec3 box_half_extent, const glm::dmat4& view,
                             const protocol::camera& camera, const glm::dmat4& projection) {
    object_draw draw;
    const glm::dmat4 model_view = view * object.model;
    const double margin = depth_range_margin * (camera.far_plane - camera.near_plane);
    bool inside = true;
    for (int corner = 0; corner < 8; ++corner) {
        const glm::dvec3 sign((corner & 1) ? 1 : -1, (corner & 2) ? 1 : -1, (corner & 4) ? 1 : -1);
        const glm::dvec4 eye = model_view * glm::dvec4(box_centre + sign * box_half_extent, 1);
        const double distance = -eye.z / eye.w; // w is 1 for an affine model; NaN fails below
        inside =
            inside && distance > camera.near_plane + margin && distance < camera.far_plane - margin;
    }
    draw.inside_depth_range = inside;

    const glm::dmat3 m(model_view);
    const double det = glm::determinant(m);
    const double longest = std::max({glm::length(m[0]), glm::length(m[1]), glm::length(m[2])});
    const double scale = longest * longest * longest;
    const bool solid = std::abs(det) >= min_solid_ratio * scale && std::isfinite(det) &&
                       std::isfinite(scale) && scale > 0;
    draw.cull_back_faces = inside && solid && is_opaque(object) && is_closed_outward(object.shape);
    // The projection scales window x by projection[0][0] and y by projection[1][1] (a
    // perspective's divide by the positive -z does not mirror): a negative one flips as a
    // mirror in the model does.
    const bool mirrored = (det < 0) != ((projection[0][0] < 0) != (projection[1][1] < 0));
    draw.front_faces_clockwise = draw.cull_back_faces && mirrored;
    return draw;
}

bool needs_depth_test(const protocol::scene& scene, const std::vector<object_draw>& draws) {
    if (scene.objects.empty()) {
        return false;
    }
    if (scene.objects.size() == 1) {
        const protocol::object& only = scene.objects.front();
        if (std::holds_alternative<protocol::plane>(only.shape)) {
            return false;
        }
        if (draws.front().cull_back_faces && draws.front().inside_depth_range &&
            is_convex_solid(only.shape)) {
            return false;
        }
    }
    const bool translucent_inside = std::all_of(
        draws.begin(), draws.end(), [&](const object_draw& d) { return d.inside_depth_range; });
    const bool all_translucent =
        std::none_of(scene.objects.begin(), scene.objects.end(), is_opaque);
    return !(translucent_inside && all_translucent);
}

std::optional<window_rect> window_bounds(const protocol::object& object, glm::dvec3 box_centre,
                                         glm::dvec3 box_half_extent, const glm::dmat4& view,
                                         const glm::dmat4& projection, std::uint32_t width,
                                         std::uint32_t height) {
    const glm::dmat4 clip_from_object = projection * view * object.model;
    double low_x = std::numeric_limits<double>::infinity();
    double low_y = low_x;
    double high_x = -low_x;
    double high_y = -low_x;
    for (int corner = 0; corner < 8; ++corner) {
        const glm::dvec3 sign((corner & 1) ? 1 : -1, (corner & 2) ? 1 : -1, (corner & 4) ? 1 : -1);
        const glm::dvec4 clip =
            clip_from_object * glm::dvec4(box_centre + sign * box_half_extent, 1);
        if (!(clip.w > 0)) { // NaN too
            return std::nullopt;
        }
        // Window coordinates: NDC [-1, 1] to [0, width] and [0, height].
        const double x = (clip.x / clip.w + 1) * 0.5 * width;
        const double y = (clip.y / clip.w + 1) * 0.5 * height;
        if (!std::isfinite(x) || !std::isfinite(y)) {
            return std::nullopt;
        }
        low_x = std::min(low_x, x);
        low_y = std::min(low_y, y);
        high_x = std::max(high_x, x);
        high_y = std::max(high_y, y);
    }
    const auto clamp_to = [](double v, std::uint32_t size) {
        return static_cast<std::int32_t>(std::clamp(v, 0.0, static_cast<double>(size)));
    };
    const std::int32_t x0 = clamp_to(std::floor(low_x) - 1, width);
    const std::int32_t y0 = clamp_to(std::floor(low_y) - 1, height);
    const std::int32_t x1 = clamp_to(std::ceil(high_x) + 1, width);
    const std::int32_t y1 = clamp_to(std::ceil(high_y) + 1, height);
    return window_rect{x0, y0, std::max(0, x1 - x0), std::max(0, y1 - y0)};
}

} // namespace halfway::renderer
