#include <halfway/protocol/mesh_size.hpp>
#include <halfway/renderer/geometry/camera_matrices.hpp>
#include <halfway/renderer/geometry/normal_matrix.hpp>
#include <halfway/renderer/geometry/teapot.hpp>
#include <halfway/renderer/geometry/teapot_patches.hpp>
#include <halfway/renderer/prediction/auto_tessellation.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>
#include <type_traits>
#include <variant>

namespace halfway::renderer {

namespace {

constexpr double pi = std::numbers::pi;
// The reference grid the error is measured on, and the extrapolation (docs/accuracy.md).
constexpr std::uint32_t reference_slices = 64;
constexpr std::uint32_t reference_stacks = 32;
constexpr double fragment_order = 2;
constexpr double vertex_order = 1;
constexpr double safety_margin = 1.5;
// Points closer than this to the silhouette are not scored (the error metric's band).
constexpr double silhouette_margin_px = 1.5;
// Fragment shading (fit to the sweep, docs/accuracy.md): the worst error of the reference grid
// is fragment_levels_per_unit x the scene's colour scale (the largest channel of the lights'
// I_d k_d + I_s k_s) for an object of reference_radius_px, growing with the object's size on
// screen as its power fragment_size_power (pixels closer to the limb are scored).
constexpr double fragment_levels_per_unit = 2.6;
constexpr double reference_radius_px = 206; // the default scene's sphere at 512 x 512
constexpr double fragment_size_power = 0.6;
// The torus's tube bends more than a sphere of its bounding radius: 1.3x the sphere's error in
// the sweep, 1.5x in the random-scene check; 1.6 covers both.
constexpr double fragment_torus_factor = 1.6;
// Gouraud across a discontinuity: cells this many pixels wide smear it within the metric's band.
constexpr double max_straddling_cell_px = 1.0;
// The chord's sagitta past which the limb's error jumps (the silhouette moves by that much).
constexpr double max_sagitta_px = 0.25;
// The teapot's grids the error is measured on (subdivisions per patch edge): 32 x 8^2 and
// 32 x 16^2 cells, as many as the sphere's 64 x 32 and 128 x 64.
constexpr std::uint32_t teapot_reference_subdivisions = 8;

struct eye_light {
    glm::dvec4 position; // eye space
    std::optional<glm::dvec3> spot_direction;
    double spot_cos_cutoff = -1;
    double spot_exponent = 0;
    const protocol::light* source = nullptr;
};

std::vector<eye_light> lights_in_eye_space(const protocol::scene& scene, const glm::dmat4& view) {
    std::vector<eye_light> out;
    for (const auto& l : scene.lights) {
        eye_light e;
        e.source = &l;
        const bool world = l.frame == protocol::light_frame::world;
        e.position = world ? view * l.position : l.position;
        if (l.spot) {
            const glm::dvec3 d = world ? glm::dmat3(view) * l.spot->direction : l.spot->direction;
            e.spot_direction = glm::normalize(d);
            e.spot_cos_cutoff = l.spot->cutoff == 90 ? 0 : std::cos(l.spot->cutoff * pi / 180);
            e.spot_exponent = l.spot->exponent;
        }
        out.push_back(e);
    }
    return out;
}

// docs/protocol.md section 3 at an eye-space point, RGB clamped to [0, 1] (what an 8-bit image
// shows). `off`: for light k, bit 2k drops its specular term and bit 2k+1 the whole light, as on
// the far side of its N.L switch or of its spot's cone edge (regime_of).
glm::dvec3 shade(const protocol::scene& scene, const std::vector<eye_light>& lights,
                 const protocol::material& m, glm::dvec3 p, glm::dvec3 n, std::uint32_t off = 0) {
    glm::dvec3 colour = glm::dvec3(m.emission) + glm::dvec3(scene.ambient) * glm::dvec3(m.ambient);
    const double n_length = glm::length(n);
    const bool has_normal = n_length > 0 && std::isfinite(n_length);
    if (has_normal) {
        n /= n_length;
    }
    const bool orthographic = scene.view.projection == protocol::projection_kind::orthographic;
    const glm::dvec3 v = orthographic ? glm::dvec3(0, 0, 1) : glm::normalize(-p);
    for (std::size_t k = 0; k < lights.size(); ++k) {
        const auto& light = lights[k];
        const auto& l = *light.source;
        const bool no_specular = k < 16 && (off & (1u << (2 * k))) != 0;
        if (k < 16 && (off & (1u << (2 * k + 1))) != 0) {
            continue;
        }
        glm::dvec3 to_light;
        double attenuation = 1;
        if (light.position.w == 0) {
            to_light = glm::normalize(glm::dvec3(light.position));
        } else {
            const glm::dvec3 d = glm::dvec3(light.position) / light.position.w - p;
            const double distance = glm::length(d);
            to_light = distance > 1e-12 * std::max(glm::length(p), 1.0) ? d / distance : n;
            attenuation = 1 / (l.attenuation.x + l.attenuation.y * distance +
                               l.attenuation.z * distance * distance);
        }
        double spot = 1;
        if (light.spot_direction) {
            const double c = glm::dot(-to_light, *light.spot_direction);
            spot = c >= light.spot_cos_cutoff ? std::pow(std::max(c, 0.0), light.spot_exponent) : 0;
        }
        glm::dvec3 term = glm::dvec3(l.ambient) * glm::dvec3(m.ambient);
        if (has_normal) {
            const double n_dot_l = glm::dot(n, to_light);
            term += std::max(n_dot_l, 0.0) * glm::dvec3(l.diffuse) * glm::dvec3(m.diffuse);
            if (n_dot_l > 0 && !no_specular) {
                double base = 0;
                if (scene.model == protocol::lighting_model::phong) {
                    base = glm::dot(2 * n_dot_l * n - to_light, v);
                } else {
                    const glm::dvec3 h = to_light + v;
                    const double h_length = glm::length(h);
                    base = h_length > 1e-12 ? glm::dot(n, h / h_length) : 0;
                }
                const double spec =
                    m.shininess == 0 ? 1 : std::pow(std::max(base, 0.0), m.shininess);
                term += spec * glm::dvec3(l.specular) * glm::dvec3(m.specular);
            }
        }
        colour += attenuation * spot * term;
    }
    return glm::clamp(colour, glm::dvec3(0), glm::dvec3(1));
}

// Which side of the equation's own discontinuities a point is on (for each light: N.L > 0,
// inside the spot's cone). A cell whose corners differ from its point there straddles one, and
// no tessellation makes its colour converge: such points are not scored (the error metric
// leaves those pixels out the same way, docs/accuracy.md).
std::uint32_t regime_of(const std::vector<eye_light>& lights, glm::dvec3 p, glm::dvec3 n) {
    std::uint32_t regime = 0;
    for (std::size_t k = 0; k < lights.size() && k < 16; ++k) {
        const auto& light = lights[k];
        const glm::dvec3 to_light =
            light.position.w == 0
                ? glm::normalize(glm::dvec3(light.position))
                : glm::normalize(glm::dvec3(light.position) / light.position.w - p);
        if (glm::dot(n, to_light) > 0) {
            regime |= 1u << (2 * k);
        }
        if (!light.spot_direction ||
            glm::dot(-to_light, *light.spot_direction) >= light.spot_cos_cutoff) {
            regime |= 1u << (2 * k + 1);
        }
    }
    return regime;
}

// A point of the primitive's parametric surface (the same parameterisation as
// renderer/src/geometry/primitives.cpp; grid_sampler's surface_at).
struct surface_point {
    glm::dvec3 position;
    glm::dvec3 normal;
};

// The teapot's patches at every quarter step of an n x n grid (n one of the reference
// subdivisions), in object space at size 1: they do not depend on the scene, so they are
// evaluated once (about 1.7 MB for n = 8 and 6.5 MB for n = 16) rather than for every frame's
// prediction. Row-major per patch, (4 n + 1)^2 points each.
const std::vector<surface_point>* teapot_quarter_grid(std::uint32_t n) {
    const auto make = [](std::uint32_t subdivisions) {
        const std::size_t side = std::size_t{4} * subdivisions + 1;
        std::vector<surface_point> points;
        points.reserve(renderer::teapot_data::patch_count * side * side);
        for (std::size_t p = 0; p < renderer::teapot_data::patch_count; ++p) {
            for (std::size_t qi = 0; qi < side; ++qi) {
                for (std::size_t qj = 0; qj < side; ++qj) {
                    const auto e = teapot::evaluate(p, double(qj) / double(side - 1),
                                                    double(qi) / double(side - 1));
                    points.push_back({teapot::to_object_space(e.position, 1),
                                      teapot::normal_to_object_space(e.normal)});
                }
            }
        }
        return points;
    };
    if (n == teapot_reference_subdivisions) {
        static const std::vector<surface_point> coarse = make(n);
        return &coarse;
    }
    if (n == 2 * teapot_reference_subdivisions) {
        static const std::vector<surface_point> fine = make(n);
        return &fine;
    }
    return nullptr;
}

double bounding_radius(const protocol::mesh& shape) {
    if (const auto* s = std::get_if<protocol::sphere>(&shape)) {
        return s->radius;
    }
    if (const auto* s = std::get_if<protocol::teapot>(&shape)) {
        return teapot::newell_bounding_radius() * s->size / teapot::newell_height;
    }
    if (const auto* s = std::get_if<protocol::torus>(&shape)) {
        return s->major_radius + s->minor_radius;
    }
    return 0;
}

// The largest grid spacing, in radians of the parameter (a teapot's: in its patches' [0, 1]):
// what the error scales with.
double spacing(const protocol::mesh& shape, std::uint32_t slices, std::uint32_t stacks) {
    if (std::holds_alternative<protocol::teapot>(shape)) {
        return 1.0 / slices;
    }
    const double around = 2 * pi / slices;
    const double along =
        std::holds_alternative<protocol::sphere>(shape) ? pi / stacks : 2 * pi / stacks;
    return std::max(around, along);
}

// How many pixels the object's bounding radius covers on screen, at its centre's depth.
double radius_in_pixels(const protocol::scene& scene, const protocol::object& object) {
    const glm::dmat4 view = look_at(scene.view.eye, scene.view.at, scene.view.up);
    const glm::dmat4 model_view = view * object.model;
    const glm::dvec3 centre = glm::dvec3(model_view * glm::dvec4(0, 0, 0, 1));
    const glm::dmat3 linear(model_view);
    const double scale =
        std::max({glm::length(linear[0]), glm::length(linear[1]), glm::length(linear[2])});
    const double radius = bounding_radius(object.shape) * scale;
    const bool orthographic = scene.view.projection == protocol::projection_kind::orthographic;
    const double pixels_per_unit =
        orthographic ? scene.image.height / (scene.view.top - scene.view.bottom)
                     : scene.image.height / 2.0 / std::tan(scene.view.fovy * pi / 360) /
                           std::max(-centre.z, 1e-300);
    return radius * pixels_per_unit;
}

// The largest channel of the lights' I_d k_d + I_s k_s at the object's centre (attenuated):
// the scale of what a wrong normal can change.
double colour_scale(const protocol::scene& scene, const protocol::object& object) {
    const glm::dmat4 view = look_at(scene.view.eye, scene.view.at, scene.view.up);
    const glm::dvec3 centre = glm::dvec3(view * object.model * glm::dvec4(0, 0, 0, 1));
    glm::dvec3 sum(0);
    for (const auto& light : lights_in_eye_space(scene, view)) {
        const auto& l = *light.source;
        double attenuation = 1;
        if (light.position.w != 0) {
            const double d = glm::length(glm::dvec3(light.position) / light.position.w - centre);
            attenuation = 1 / (l.attenuation.x + l.attenuation.y * d + l.attenuation.z * d * d);
        }
        sum += std::min(attenuation, 1e6) *
               (glm::dvec3(l.diffuse) * glm::dvec3(object.surface.diffuse) +
                glm::dvec3(l.specular) * glm::dvec3(object.surface.specular));
    }
    return std::max({sum.r, sum.g, sum.b});
}

// Step 1 (vertex shading): the measured worst error of the grid, in levels, in the cells that
// straddle none of the equation's discontinuities (`smooth`) and in those that do
// (`straddling`: there Gouraud smears the jump over the whole cell, which only shrinks out of
// sight once the cell is about a pixel wide).
struct grid_error {
    double smooth = 0;
    double straddling = 0;
    // The RMS over RGB of the smooth cells' points, each weighted by its cell's area on screen
    // (as an image's RMS weighs pixels): its ratio to `smooth` is the shape of the error.
    double smooth_rms = 0;
    // The farthest a cell's centre lies from its corners' mean, in pixels at the object's
    // depth, over every cell (a teapot's only: the sagitta the silhouette moves by).
    double sagitta_px = 0;
};

// The sin and cos of the parameter at every quarter of a grid step of `steps` steps over `turn`.
std::vector<std::array<double, 2>> quarter_table(std::uint32_t steps, double turn) {
    std::vector<std::array<double, 2>> table(std::size_t{4} * steps + 1);
    for (std::size_t k = 0; k < table.size(); ++k) {
        const double angle = turn * (double(k) / 4) / steps;
        table[k] = {std::sin(angle), std::cos(angle)};
    }
    return table;
}

// One object's grid of slices x stacks cells (per patch, for a teapot) sampled in double: the
// exact shading at five points of every cell against what the drawn cell shows there.
class grid_sampler {
public:
    grid_sampler(const protocol::scene& scene, const protocol::object& object, std::uint32_t slices,
                 std::uint32_t stacks)
        : scene_(scene), object_(object), slices_(slices), stacks_(stacks),
          view_(look_at(scene.view.eye, scene.view.at, scene.view.up)),
          model_view_(view_ * object.model), normals_(normal_matrix(glm::dmat3(model_view_))),
          lights_(lights_in_eye_space(scene, view_)),
          projection_(projection_matrix(scene.view,
                                        double(scene.image.width) / double(scene.image.height))),
          orthographic_(scene.view.projection == protocol::projection_kind::orthographic),
          vertex_shading_(scene.shading == protocol::shading_mode::vertex),
          radius_px_(radius_in_pixels(scene, object)),
          is_sphere_(std::holds_alternative<protocol::sphere>(object.shape)),
          torus_(std::get_if<protocol::torus>(&object.shape)),
          pot_(std::get_if<protocol::teapot>(&object.shape)),
          sphere_radius_(is_sphere_ ? std::get<protocol::sphere>(object.shape).radius : 0.0),
          along_(quarter_table(stacks, is_sphere_ ? pi : 2 * pi)),
          around_(quarter_table(slices, 2 * pi)),
          teapot_table_(pot_ != nullptr && slices == stacks ? teapot_quarter_grid(slices)
                                                            : nullptr),
          table_side_(std::size_t{4} * slices + 1) {
        // Points 1.5 px or less from the silhouette are not scored.
        const double inner = std::max(0.0, 1 - silhouette_margin_px / std::max(radius_px_, 1e-300));
        min_facing_ = std::sqrt(std::max(0.0, 1 - inner * inner));
        // Pixels per eye-space unit at the object's depth (for the sagitta).
        const double eye_scale = glm::length(glm::dmat3(model_view_)[0]);
        pixels_per_unit_ = radius_px_ / std::max(bounding_radius(object.shape) * eye_scale, 1e-300);
    }

    grid_error measure() {
        const std::size_t patch_count = pot_ != nullptr ? renderer::teapot_data::patch_count : 1;
        for (patch_ = 0; patch_ < patch_count; ++patch_) {
            build_grid();
            for (std::uint32_t i = 0; i < stacks_; ++i) {
                for (std::uint32_t j = 0; j < slices_; ++j) {
                    score_cell(i, j);
                }
            }
        }
        worst_.smooth *= 255;
        worst_.straddling *= 255;
        worst_.smooth_rms =
            weight_sum_ > 0 ? 255 * std::sqrt(weighted_square_sum_ / weight_sum_) : 0;
        return worst_;
    }

private:
    // Shading is most of the cost, so a point is shaded only once it is known to be scored (a
    // sample) or to be the corner of a scored sample's cell.
    struct vertex {
        glm::dvec3 position; // eye space
        glm::dvec3 normal;   // eye space, unit
        glm::dvec3 colour;   // clamped, once shaded
        std::uint32_t regime = 0;
        bool shaded = false;
    };
    // Where a cell is sampled, in quarters of a grid step from its first corner.
    static constexpr std::array<std::array<int, 2>, 5> samples{
        {{2, 2}, {1, 1}, {3, 1}, {1, 3}, {3, 3}}};

    // The surface at row `qi` and column `qj`, in quarters of a grid step: rows of stacks are
    // the angle pi i / stacks on a sphere (from the pole), 2 pi i / stacks round a torus's tube;
    // columns are 2 pi j / slices round the axis. A teapot is sampled patch by patch, each
    // patch a stacks x slices grid over its [0, 1]^2.
    surface_point surface_at(std::size_t qi, std::size_t qj) const {
        if (teapot_table_ != nullptr) {
            const surface_point& p =
                (*teapot_table_)[(patch_ * table_side_ + qi) * table_side_ + qj];
            return surface_point{pot_->size * p.position, p.normal};
        }
        if (pot_ != nullptr) {
            const auto p = teapot::evaluate(patch_, double(qj) / (4.0 * slices_),
                                            double(qi) / (4.0 * stacks_));
            return surface_point{teapot::to_object_space(p.position, pot_->size),
                                 teapot::normal_to_object_space(p.normal)};
        }
        const auto [sin_a, cos_a] = along_[qi];
        const auto [sin_r, cos_r] = around_[qj];
        if (torus_ == nullptr) {
            const glm::dvec3 n{sin_a * cos_r, cos_a, -sin_a * sin_r};
            return surface_point{sphere_radius_ * n, n};
        }
        const double reach = torus_->major_radius + torus_->minor_radius * cos_a;
        const glm::dvec3 n{cos_a * cos_r, sin_a, -cos_a * sin_r};
        return surface_point{{reach * cos_r, torus_->minor_radius * sin_a, -reach * sin_r}, n};
    }

    // In eye space, the normal not yet unit (unit_normal makes it so).
    vertex eye_vertex_raw(std::size_t qi, std::size_t qj) const {
        const auto p = surface_at(qi, qj);
        vertex v;
        v.position = glm::dvec3(model_view_ * glm::dvec4(p.position, 1));
        v.normal = normals_ * p.normal;
        return v;
    }

    static void unit_normal(vertex& v) {
        const double length = glm::length(v.normal);
        if (length > 0) {
            v.normal /= length;
        }
    }

    vertex eye_vertex(std::size_t qi, std::size_t qj) const {
        vertex v = eye_vertex_raw(qi, qj);
        unit_normal(v);
        return v;
    }

    void shade_vertex(vertex& v) const {
        if (!v.shaded) {
            v.colour = shade(scene_, lights_, object_.surface, v.position, v.normal);
            v.regime = regime_of(lights_, v.position, v.normal);
            v.shaded = true;
        }
    }

    vertex& at(std::uint32_t i, std::uint32_t j) {
        return grid_[std::size_t{i} * (slices_ + 1) + j];
    }

    // The current patch's corners, in eye space.
    void build_grid() {
        grid_.clear();
        grid_.reserve(std::size_t{stacks_ + 1} * (slices_ + 1));
        for (std::uint32_t i = 0; i <= stacks_; ++i) {
            for (std::uint32_t j = 0; j <= slices_; ++j) {
                grid_.push_back(eye_vertex(std::size_t{4} * i, std::size_t{4} * j));
            }
        }
    }

    // A cell's area in pixels, from its corners projected (the quad's shoelace).
    double screen_area(const vertex* const* corners) const {
        glm::dvec2 pixel[4];
        for (int k = 0; k < 4; ++k) {
            const glm::dvec4 clip = projection_ * glm::dvec4(corners[k]->position, 1);
            const double w = std::abs(clip.w) > 1e-300 ? clip.w : 1e-300;
            pixel[k] =
                glm::dvec2(clip.x / w * scene_.image.width, clip.y / w * scene_.image.height) / 2.0;
        }
        const int order[4] = {0, 1, 3, 2}; // around the cell
        double twice = 0;
        for (int k = 0; k < 4; ++k) {
            const glm::dvec2 a = pixel[order[k]];
            const glm::dvec2 b = pixel[order[(k + 1) % 4]];
            twice += a.x * b.y - a.y * b.x;
        }
        return std::abs(twice) / 2;
    }

    void score_cell(std::uint32_t i, std::uint32_t j) {
        vertex* corners[4] = {&at(i, j), &at(i + 1, j), &at(i, j + 1), &at(i + 1, j + 1)};
        if (pot_ != nullptr) {
            const glm::dvec3 mean = (corners[0]->position + corners[1]->position +
                                     corners[2]->position + corners[3]->position) /
                                    4.0;
            const glm::dvec3 centre =
                eye_vertex(std::size_t{4} * i + 2, std::size_t{4} * j + 2).position;
            worst_.sagitta_px =
                std::max(worst_.sagitta_px, glm::length(centre - mean) * pixels_per_unit_);
        }
        double area = -1; // once a sample is scored
        for (const auto& [quarter_u, quarter_w] : samples) {
            vertex exact =
                eye_vertex_raw(std::size_t{4} * i + quarter_u, std::size_t{4} * j + quarter_w);
            if (!scored(exact)) {
                continue;
            }
            shade_vertex(exact);
            for (vertex* c : corners) {
                shade_vertex(*c);
            }
            if (area < 0) {
                area = screen_area(corners);
            }
            score_sample(corners, exact, quarter_u / 4.0, quarter_w / 4.0, area);
        }
    }

    // Whether a sample point is scored: facing the eye by more than the silhouette margin and
    // inside the view volume. Makes the normal unit when it gets that far.
    bool scored(vertex& exact) const {
        // A point facing away fails the facing test whatever the lengths (min_facing is not
        // negative): rejected on the sign alone, before the two square roots and divisions the
        // test costs. About half the points of a closed surface.
        if (glm::dot(exact.normal, orthographic_ ? glm::dvec3(0, 0, 1) : -exact.position) < 0) {
            return false;
        }
        unit_normal(exact);
        const glm::dvec3 to_eye =
            orthographic_ ? glm::dvec3(0, 0, 1) : glm::normalize(-exact.position);
        if (glm::dot(exact.normal, to_eye) < min_facing_) {
            return false;
        }
        const glm::dvec4 clip = projection_ * glm::dvec4(exact.position, 1);
        return !(clip.w <= 0 || std::abs(clip.x) > clip.w || std::abs(clip.y) > clip.w ||
                 clip.z < 0 || clip.z > clip.w);
    }

    // The shaded sample `exact` at (u, w) of the cell against what the cell draws there.
    void score_sample(vertex* const* corners, const vertex& exact, double u, double w,
                      double area) {
        const bool straddles = std::any_of(
            corners, corners + 4, [&](const vertex* c) { return c->regime != exact.regime; });
        if (straddles) {
            score_straddling(corners, exact);
            return;
        }
        const double weights[4] = {(1 - u) * (1 - w), u * (1 - w), (1 - u) * w, u * w};
        glm::dvec3 drawn(0);
        if (vertex_shading_) {
            for (int k = 0; k < 4; ++k) {
                drawn += weights[k] * corners[k]->colour;
            }
        } else {
            glm::dvec3 p(0);
            glm::dvec3 n(0);
            for (int k = 0; k < 4; ++k) {
                p += weights[k] * corners[k]->position;
                n += weights[k] * corners[k]->normal;
            }
            drawn = shade(scene_, lights_, object_.surface, p, n);
        }
        const glm::dvec3 error = glm::abs(drawn - exact.colour);
        worst_.smooth = std::max({worst_.smooth, error.r, error.g, error.b});
        weighted_square_sum_ += area * glm::dot(error, error) / 3;
        weight_sum_ += area;
    }

    // The height of the step Gouraud smears across a cell that straddles a discontinuity: at
    // each corner on the lit side, what the terms that switch off across the cell contribute
    // there.
    void score_straddling(vertex* const* corners, const vertex& exact) {
        for (int k = 0; k < 4; ++k) {
            const vertex* c = corners[k];
            const std::uint32_t switching = c->regime & ~exact.regime;
            std::uint32_t differing = 0;
            for (int m = 0; m < 4; ++m) {
                differing |= c->regime & ~corners[m]->regime;
            }
            const std::uint32_t off = switching | differing;
            if (off == 0) {
                continue;
            }
            const glm::dvec3 step = glm::abs(
                c->colour - shade(scene_, lights_, object_.surface, c->position, c->normal, off));
            worst_.straddling = std::max({worst_.straddling, step.r, step.g, step.b});
        }
    }

    const protocol::scene& scene_;
    const protocol::object& object_;
    const std::uint32_t slices_;
    const std::uint32_t stacks_;
    const glm::dmat4 view_;
    const glm::dmat4 model_view_;
    const glm::dmat3 normals_;
    const std::vector<eye_light> lights_;
    const glm::dmat4 projection_;
    const bool orthographic_;
    const bool vertex_shading_;
    const double radius_px_;
    const bool is_sphere_;
    const protocol::torus* const torus_;
    const protocol::teapot* const pot_;
    const double sphere_radius_;
    const std::vector<std::array<double, 2>> along_;
    const std::vector<std::array<double, 2>> around_;
    const std::vector<surface_point>* const teapot_table_;
    const std::size_t table_side_;
    double min_facing_ = 0;
    double pixels_per_unit_ = 0;
    std::size_t patch_ = 0;
    std::vector<vertex> grid_;
    grid_error worst_;
    double weighted_square_sum_ = 0;
    double weight_sum_ = 0;
};

grid_error sampled_error(const protocol::scene& scene, const protocol::object& object,
                         std::uint32_t slices, std::uint32_t stacks) {
    return grid_sampler(scene, object, slices, stacks).measure();
}

// What the predictor knows of one object, measured once: the error at a reference spacing
// and how it falls with the spacing, and the spacings past which other errors take over.
struct error_model {
    double reference_spacing = 0;
    double reference_error = 0; // levels at reference_spacing, margin included
    double order = 2;
    // Spacing past which the silhouette moves (max_sagitta_px), and past which Gouraud's smear
    // across a discontinuity leaves the metric's band (vertex shading), with that smear's size.
    double sagitta_spacing = 0;
    double discontinuity_spacing = std::numeric_limits<double>::infinity();
    double discontinuity_error = 0;
    // The RMS the measured grid showed as a fraction of its worst (smooth) error.
    double rms_to_max = 0;

    // The worst error at spacing `h` on the pixels shading decides (the metric's: silhouettes
    // apart), whether or not the silhouette itself is fine enough.
    double predict_shading(double h) const {
        double e = reference_error * std::pow(h / reference_spacing, order);
        if (h > discontinuity_spacing) {
            e = std::max(e, discontinuity_error);
        }
        return e;
    }

    // The RMS over those pixels at spacing `h` (discontinuities, like the metric, left out).
    double predict_rms(double h) const {
        return rms_to_max * reference_error * std::pow(h / reference_spacing, order);
    }

    // The largest spacing that meets a budget of `max_error` levels, and no coarser than the
    // silhouette (and a discontinuity's smear, when it alone would break the budget) allow.
    double wanted_spacing(double max_error) const {
        double wanted =
            reference_spacing * std::pow(max_error / std::max(reference_error, 1e-12), 1 / order);
        wanted = std::min(wanted, sagitta_spacing);
        if (discontinuity_error > max_error) {
            wanted = std::min(wanted, discontinuity_spacing);
        }
        return wanted;
    }

    // What a tessellation is chosen by: the shading error, or 255 where the silhouette itself
    // moves by more than max_sagitta_px.
    double predict(double h) const {
        if (h > sagitta_spacing) {
            return 255;
        }
        return predict_shading(h);
    }
};

// The model from two measured grids, the finer at `fine_spacing`: its error with the margin,
// the order from their ratio (about 2 where a highlight's curvature dominates, 1 where a kink,
// the clamp or the terminator, does; clamped to [1, 2], the range the sweep shows), the worst
// discontinuity smear, and the RMS's shape.
void set_measured(error_model& model, const grid_error& coarse, const grid_error& fine,
                  double fine_spacing) {
    model.reference_spacing = fine_spacing;
    model.reference_error = safety_margin * fine.smooth;
    model.order =
        fine.smooth > 0 && coarse.smooth > 0
            ? std::clamp(std::log2(coarse.smooth / fine.smooth), vertex_order, fragment_order)
            : vertex_order;
    model.discontinuity_error = safety_margin * std::max(coarse.straddling, fine.straddling);
    model.rms_to_max = fine.smooth > 0 ? fine.smooth_rms / fine.smooth : 0;
}

// The angle a sphere's or torus's chord may span before its sagitta, on an object of
// `radius_px` on screen, moves the silhouette by more than max_sagitta_px.
double sagitta_spacing_of(double radius_px) {
    return 2 * std::acos(std::max(-1.0, 1 - max_sagitta_px / radius_px));
}

// Under Gouraud, a sphere or torus drawn with no more cells than the finer reference grid is
// measured on the grid it is drawn with, as the reference grids are, rather than extrapolated
// to from them: one grid sampled instead of two (the default 64 x 32 is a fifth of the points of
// the pair), and the measurement of the very cells drawn rather than a fit through two others.
bool measured_as_drawn(const protocol::scene& scene, const protocol::object& object,
                       std::uint32_t slices, std::uint32_t stacks) {
    return scene.shading == protocol::shading_mode::vertex &&
           (std::holds_alternative<protocol::sphere>(object.shape) ||
            std::holds_alternative<protocol::torus>(object.shape)) &&
           std::uint64_t{slices} * stacks <=
               std::uint64_t{2 * reference_slices} * (2 * reference_stacks);
}

// The model of a grid measured as drawn (measured_as_drawn): its reference is that grid, so
// predict_shading and predict_rms at its spacing give the measurement with the margin.
error_model model_as_drawn(const protocol::scene& scene, const protocol::object& object,
                           std::uint32_t slices, std::uint32_t stacks) {
    const double radius_px = std::max(radius_in_pixels(scene, object), 1e-300);
    const auto measured = sampled_error(scene, object, slices, stacks);
    error_model model;
    model.reference_spacing = spacing(object.shape, slices, stacks);
    model.reference_error = safety_margin * measured.smooth;
    model.order = vertex_order;
    model.discontinuity_error = safety_margin * measured.straddling;
    model.discontinuity_spacing = max_straddling_cell_px / radius_px;
    model.rms_to_max = measured.smooth > 0 ? measured.smooth_rms / measured.smooth : 0;
    model.sagitta_spacing = sagitta_spacing_of(radius_px);
    return model;
}

// `with_rms`: also the RMS's shape (it costs a grid's sampling under fragment shading).
error_model model_of(const protocol::scene& scene, const protocol::object& object,
                     bool with_rms = false) {
    error_model model;
    const double radius_px = std::max(radius_in_pixels(scene, object), 1e-300);
    if (std::holds_alternative<protocol::teapot>(object.shape)) {
        // No fit: measured on two grids in both shading modes, as Gouraud is on the sphere,
        // the order from their ratio clamped to [1, 2]; the sagitta measured too (it falls as
        // h^2). A discontinuity's smear leaves the metric's band once a cell is a pixel wide:
        // the longest patch edge (the body's quarter circles, at most pi in Newell's units)
        // over subdivisions.
        constexpr std::uint32_t n = teapot_reference_subdivisions;
        const auto coarse = sampled_error(scene, object, n, n);
        const auto fine = sampled_error(scene, object, 2 * n, 2 * n);
        set_measured(model, coarse, fine, spacing(object.shape, 2 * n, 2 * n));
        model.sagitta_spacing =
            model.reference_spacing * std::sqrt(max_sagitta_px / std::max(fine.sagitta_px, 1e-300));
        if (scene.shading == protocol::shading_mode::vertex) {
            const double longest_edge_px =
                std::numbers::pi * radius_px / teapot::newell_bounding_radius();
            model.discontinuity_spacing = max_straddling_cell_px / longest_edge_px;
        } else {
            model.discontinuity_error = 0; // fragment shading keeps a step sharp
        }
        return model;
    }
    model.sagitta_spacing = sagitta_spacing_of(radius_px);
    if (scene.shading == protocol::shading_mode::vertex) {
        // Measured on two grids (set_measured).
        const auto coarse = sampled_error(scene, object, reference_slices, reference_stacks);
        const auto fine = sampled_error(scene, object, 2 * reference_slices, 2 * reference_stacks);
        set_measured(model, coarse, fine,
                     spacing(object.shape, 2 * reference_slices, 2 * reference_stacks));
        model.discontinuity_spacing = max_straddling_cell_px / radius_px;
        return model;
    }
    model.reference_spacing = spacing(object.shape, reference_slices, reference_stacks);
    const double primitive =
        std::holds_alternative<protocol::torus>(object.shape) ? fragment_torus_factor : 1.0;
    model.reference_error =
        safety_margin * primitive * fragment_levels_per_unit * colour_scale(scene, object) *
        std::pow(std::max(radius_px, 1.0) / reference_radius_px, fragment_size_power);
    model.order = fragment_order;
    if (with_rms) {
        // The fit is of the worst error only; the RMS takes its shape from the reference grid
        // measured as the fragment stage shades it (interpolated position and normal).
        const auto measured = sampled_error(scene, object, reference_slices, reference_stacks);
        model.rms_to_max = measured.smooth > 0 ? measured.smooth_rms / measured.smooth : 0;
    }
    return model;
}

} // namespace

double predict_max_error(const protocol::scene& scene, std::size_t index, std::uint32_t slices,
                         std::uint32_t stacks) {
    const auto& object = scene.objects.at(index);
    return model_of(scene, object).predict(spacing(object.shape, slices, stacks));
}

namespace {

// The choice for one sphere or torus with an "auto" count.
template <typename Primitive>
tessellation_choice choose(const protocol::scene& scene, std::size_t index, const Primitive& shape,
                           const protocol::automatic_tessellation& budget,
                           const error_model& model) {
    const auto& object = scene.objects[index];
    const double wanted = model.wanted_spacing(budget.max_error);
    const double reference_spacing = spacing(object.shape, reference_slices, reference_stacks);
    const double refine = std::max(1.0 / 8, reference_spacing / wanted);
    // Never past the worst case the parser checked the limits against; a fixed count is that
    // count.
    const protocol::grid_size most = protocol::most_auto_may_choose(shape);
    const auto pick = [&](const protocol::tessellation_count& count, std::uint32_t reference,
                          std::uint32_t minimum, std::uint32_t cap) {
        if (!count.is_automatic()) {
            return cap;
        }
        const double ideal = std::ceil(reference * refine);
        return std::clamp<std::uint32_t>(std::uint32_t(std::min(ideal, 1e9)), minimum, cap);
    };
    tessellation_choice choice;
    choice.object = index;
    choice.max_error = budget.max_error;
    choice.slices = pick(shape.slices, reference_slices, Primitive::min_slices, most.slices);
    choice.stacks = pick(shape.stacks, reference_stacks, Primitive::min_stacks, most.stacks);
    choice.predicted_max_error = model.predict(spacing(object.shape, choice.slices, choice.stacks));
    choice.meets_budget = choice.predicted_max_error <= budget.max_error * (1 + 1e-9);
    return choice;
}

// The choice for a teapot with "auto" subdivisions: reported as subdivisions x subdivisions.
tessellation_choice choose_teapot(const protocol::scene& scene, std::size_t index,
                                  const protocol::teapot& shape,
                                  const protocol::automatic_tessellation& budget,
                                  const error_model& model) {
    const auto& object = scene.objects[index];
    const double wanted = model.wanted_spacing(budget.max_error);
    const double ideal = std::ceil(1 / std::max(wanted, 1e-9));
    const std::uint32_t subdivisions = std::clamp<std::uint32_t>(
        std::uint32_t(std::min(ideal, 1e9)), protocol::teapot::min_subdivisions,
        protocol::most_auto_may_choose(shape));
    tessellation_choice choice;
    choice.object = index;
    choice.max_error = budget.max_error;
    choice.slices = choice.stacks = subdivisions;
    choice.predicted_max_error = model.predict(spacing(object.shape, subdivisions, subdivisions));
    choice.meets_budget = choice.predicted_max_error <= budget.max_error * (1 + 1e-9);
    return choice;
}

} // namespace

namespace {

bool has_predictor(const protocol::scene& scene, const protocol::object& object) {
    return std::visit(
        [&](const auto& shape) {
            using shape_type = std::decay_t<decltype(shape)>;
            if constexpr (std::is_same_v<shape_type, protocol::sphere> ||
                          std::is_same_v<shape_type, protocol::torus> ||
                          std::is_same_v<shape_type, protocol::teapot>) {
                return true;
            } else if constexpr (std::is_same_v<shape_type, protocol::box> ||
                                 std::is_same_v<shape_type, protocol::plane>) {
                return scene.shading == protocol::shading_mode::fragment;
            } else {
                return false;
            }
        },
        object.shape);
}

// The choices for the scene's "auto" counts and, with `predict`, the frame's prediction at the
// tessellation drawn (the choices where "auto"), measuring each object's error model once: the
// model "auto" chooses by is the one the error is predicted from.
resolved_frame choose_and_predict(const protocol::scene& scene, bool predict) {
    resolved_frame out;
    // One object without a predictor makes the frame's "unknown": only "auto" needs a model.
    predict =
        predict && std::all_of(scene.objects.begin(), scene.objects.end(),
                               [&](const auto& object) { return has_predictor(scene, object); });
    shading_error_prediction frame;
    for (std::size_t index = 0; index < scene.objects.size(); ++index) {
        const auto& object = scene.objects[index];
        std::visit(
            [&](const auto& shape) {
                using shape_type = std::decay_t<decltype(shape)>;
                constexpr bool is_teapot = std::is_same_v<shape_type, protocol::teapot>;
                if constexpr (std::is_same_v<shape_type, protocol::sphere> ||
                              std::is_same_v<shape_type, protocol::torus> || is_teapot) {
                    const auto* budget = protocol::automatic_of(shape);
                    if (budget == nullptr && !predict) {
                        return;
                    }
                    // The reference model: what "auto" chooses by, and the prediction of a grid
                    // not measured as drawn. The RMS's shape costs a grid's sampling under
                    // fragment shading: only when predicting.
                    std::optional<error_model> model;
                    std::uint32_t slices = 0;
                    std::uint32_t stacks = 0;
                    if (budget != nullptr) {
                        model = model_of(scene, object, predict);
                        if constexpr (is_teapot) {
                            out.choices.push_back(
                                choose_teapot(scene, index, shape, *budget, *model));
                        } else {
                            out.choices.push_back(choose(scene, index, shape, *budget, *model));
                        }
                        slices = out.choices.back().slices;
                        stacks = out.choices.back().stacks;
                    } else if constexpr (is_teapot) {
                        slices = stacks = *shape.subdivisions.fixed();
                    } else {
                        slices = *shape.slices.fixed();
                        stacks = *shape.stacks.fixed();
                    }
                    if (predict) {
                        // A fixed grid and a choice alike, so that the prediction is the same
                        // whether "auto" was resolved before or not.
                        bool as_drawn = false;
                        if constexpr (!is_teapot) {
                            as_drawn = measured_as_drawn(scene, object, slices, stacks);
                        }
                        const error_model drawn =
                            as_drawn ? model_as_drawn(scene, object, slices, stacks)
                            : model  ? *model
                                     : model_of(scene, object, true);
                        const double h = spacing(object.shape, slices, stacks);
                        frame.max_levels = std::max(frame.max_levels, drawn.predict_shading(h));
                        frame.rms_levels = std::max(frame.rms_levels, drawn.predict_rms(h));
                    }
                }
                // Otherwise a box or a plane shaded per fragment: flat faces are the true
                // surface, their constant normal exact (0). Gouraud across a face has no
                // predictor (has_predictor).
            },
            object.shape);
    }
    if (predict) {
        out.predicted = frame;
    }
    return out;
}

void apply_choices(protocol::scene& scene, const std::vector<tessellation_choice>& choices) {
    for (const tessellation_choice& choice : choices) {
        std::visit(
            [&](auto& shape) {
                using shape_type = std::decay_t<decltype(shape)>;
                if constexpr (std::is_same_v<shape_type, protocol::sphere> ||
                              std::is_same_v<shape_type, protocol::torus>) {
                    shape.slices = choice.slices;
                    shape.stacks = choice.stacks;
                } else if constexpr (std::is_same_v<shape_type, protocol::teapot>) {
                    shape.subdivisions = choice.slices;
                }
            },
            scene.objects[choice.object].shape);
    }
}

} // namespace

std::vector<tessellation_choice> choose_tessellation(const protocol::scene& scene) {
    return choose_and_predict(scene, false).choices;
}

bool has_auto_tessellation(const protocol::scene& scene) {
    return std::any_of(scene.objects.begin(), scene.objects.end(), [](const auto& object) {
        return std::visit(
            [](const auto& shape) {
                using shape_type = std::decay_t<decltype(shape)>;
                if constexpr (std::is_same_v<shape_type, protocol::sphere> ||
                              std::is_same_v<shape_type, protocol::torus> ||
                              std::is_same_v<shape_type, protocol::teapot>) {
                    return protocol::automatic_of(shape) != nullptr;
                } else {
                    return false;
                }
            },
            object.shape);
    });
}

std::vector<tessellation_choice> resolve_auto_tessellation(protocol::scene& scene) {
    auto choices = choose_tessellation(scene);
    apply_choices(scene, choices);
    return choices;
}

resolved_frame resolve_auto_tessellation_and_predict(protocol::scene& scene) {
    auto resolved = choose_and_predict(scene, true);
    apply_choices(scene, resolved.choices);
    return resolved;
}

std::string describe(const std::vector<tessellation_choice>& choices) {
    std::string out;
    for (const auto& c : choices) {
        char text[160];
        std::snprintf(text, sizeof text, "%sobjects/%zu=%ux%u;predicted=%.3g;max_error=%g%s",
                      out.empty() ? "" : ", ", c.object, c.slices, c.stacks, c.predicted_max_error,
                      c.max_error, c.meets_budget ? "" : ";capped");
        out += text;
    }
    return out;
}

std::optional<shading_error_prediction> predict_shading_error(const protocol::scene& scene) {
    return choose_and_predict(scene, true).predicted;
}

std::string describe(const std::optional<shading_error_prediction>& predicted) {
    if (!predicted) {
        return "unknown";
    }
    char text[64];
    std::snprintf(text, sizeof text, "max=%.3g, rms=%.3g", predicted->max_levels,
                  predicted->rms_levels);
    return text;
}

} // namespace halfway::renderer
