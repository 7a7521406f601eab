#include <halfway/protocol/mesh_size.hpp>
#include <halfway/renderer/geometry/primitives.hpp>
#include <halfway/renderer/geometry/teapot.hpp>
#include <halfway/renderer/geometry/teapot_patches.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace halfway::renderer {

namespace {

using index_t = std::uint32_t;

// (cos, sin) of 2 pi k / n. The angle is reduced to [0, pi/4] with integer arithmetic first,
// so quarter turns are exact (a radian argument would leave 1e-16 residues where 0 belongs)
// and k = n repeats k = 0 bit for bit, which keeps duplicated seam vertices identical.
glm::dvec2 turn(std::uint64_t k, std::uint64_t n) {
    k %= n;
    const std::uint64_t quadrant = 4 * k / n;
    const std::uint64_t rest = 4 * k % n; // the angle within the quadrant is (pi/2) rest / n
    constexpr double quarter = std::numbers::pi / 2;
    double c = 0;
    double s = 0;
    if (2 * rest <= n) {
        const double a = quarter * (static_cast<double>(rest) / static_cast<double>(n));
        c = std::cos(a);
        s = std::sin(a);
    } else {
        const double b = quarter * (static_cast<double>(n - rest) / static_cast<double>(n));
        c = std::sin(b);
        s = std::cos(b);
    }
    switch (quadrant) {
    case 0:
        return {c, s};
    case 1:
        return {-s, c};
    case 2:
        return {-c, -s};
    default:
        return {s, -c};
    }
}

// t in [-1, 1] for k in [0, n], exactly -1, 0 (n even) and 1 at the ends and the middle, and
// antisymmetric, so grid lines at the edges of a primitive land exactly on them.
double centred_fraction(std::uint64_t k, std::uint64_t n) {
    return (2 * static_cast<double>(k) - static_cast<double>(n)) / static_cast<double>(n);
}

// Geometry has a definite count: an "auto" one must have been chosen first.
std::uint32_t fixed_count(const protocol::tessellation_count& count) {
    if (const auto fixed = count.fixed()) {
        return *fixed;
    }
    throw std::invalid_argument(
        "an \"auto\" slices or stacks reached the geometry builder unresolved "
        "(renderer::resolve_auto_tessellation chooses it)");
}

// The point k / n of the cubic Bezier curve c (a patch's edge), evaluated in whichever
// direction puts the lexicographically smaller end point first, so that the two patches sharing
// the edge (in either direction) get the same bits; a curve collapsed to a point is that point.
glm::dvec3 edge_point(std::array<glm::dvec3, 4> c, std::uint32_t k, std::uint32_t n) {
    if (c[1] == c[0] && c[2] == c[0] && c[3] == c[0]) {
        return c[0];
    }
    const auto less = [](const glm::dvec3& a, const glm::dvec3& b) {
        return std::lexicographical_compare(&a.x, &a.x + 3, &b.x, &b.x + 3);
    };
    if (less(c[3], c[0]) || (c[3] == c[0] && less(c[2], c[1]))) {
        std::reverse(c.begin(), c.end());
        k = n - k;
    }
    const double t = double(k) / double(n);
    const double s = double(n - k) / double(n);
    return s * s * s * c[0] + 3 * t * s * s * c[1] + 3 * t * t * s * c[2] + t * t * t * c[3];
}

// Reserves exactly what protocol::drawn_size says the primitive draws: the counts live in one
// place, and a test holds every builder to them.
void reserve(mesh_data& mesh, const protocol::mesh& shape) {
    const auto size = protocol::drawn_size(shape);
    if (!size || size->vertices > std::numeric_limits<index_t>::max()) {
        throw std::length_error("primitive has more vertices than 32-bit indices can address");
    }
    mesh.positions.reserve(size->vertices);
    mesh.normals.reserve(size->vertices);
    mesh.indices.reserve(3 * size->triangles);
}

index_t next_index(const mesh_data& mesh) {
    return static_cast<index_t>(mesh.positions.size());
}

void add_vertex(mesh_data& mesh, glm::dvec3 position, glm::dvec3 normal) {
    mesh.positions.push_back(position);
    mesh.normals.push_back(normal);
}

void add_triangle(mesh_data& mesh, index_t a, index_t b, index_t c) {
    mesh.indices.insert(mesh.indices.end(), {a, b, c});
}

// A disc at height y facing `up ? +y : -y`: centre, then slices + 1 rim vertices at the given
// radius (positions identical to a side's rim, so the seam between them is closed).
// The quads (i, j) (i, j+1) (i+1, j+1) (i+1, j) of a (stacks + 1) x (slices + 1) side grid
// starting at vertex 0, each as the triangles (i, j) (i, j+1) (i+1, j+1) and (i, j) (i+1, j+1)
// (i+1, j); `apex_row` leaves out the second one in the last row, where a cone's (i+1, j) and
// (i+1, j+1) are both the apex.
void add_side_grid(mesh_data& mesh, index_t stacks, index_t slices, bool apex_row,
                   stop_poll& poll) {
    const index_t row = slices + 1;
    for (index_t i = 0; i < stacks; ++i) {
        poll.step(2 * std::size_t{slices});
        for (index_t j = 0; j < slices; ++j) {
            const index_t a = i * row + j; // (i, j)
            const index_t b = a + 1;       // (i, j+1)
            const index_t d = a + row;     // (i+1, j)
            const index_t c = d + 1;       // (i+1, j+1)
            add_triangle(mesh, a, b, c);
            if (!apex_row || i + 1 < stacks) {
                add_triangle(mesh, a, c, d);
            }
        }
    }
}

void add_cap(mesh_data& mesh, double radius, double y, std::uint32_t slices, bool up,
             stop_poll& poll) {
    const glm::dvec3 normal(0, up ? 1 : -1, 0);
    const index_t centre = next_index(mesh);
    add_vertex(mesh, {0, y, 0}, normal);
    for (std::uint32_t j = 0; j <= slices; ++j) {
        poll.step();
        const glm::dvec2 cs = turn(j, slices);
        add_vertex(mesh, {radius * cs.x, y, -(radius * cs.y)}, normal);
    }
    for (index_t j = 0; j < slices; ++j) {
        poll.step();
        const index_t rim = centre + 1 + j;
        if (up) {
            add_triangle(mesh, centre, rim, rim + 1);
        } else {
            add_triangle(mesh, centre, rim + 1, rim);
        }
    }
}

} // namespace

mesh_data build_sphere(const protocol::sphere& shape, const stop_predicate& should_stop) {
    stop_poll poll(should_stop);
    const std::uint32_t slices = fixed_count(shape.slices);
    const std::uint32_t stacks = fixed_count(shape.stacks);
    mesh_data mesh;
    reserve(mesh, shape);
    for (std::uint32_t i = 0; i <= stacks; ++i) {
        poll.step(std::size_t{slices} + 1);
        const glm::dvec2 theta = turn(i, 2ull * stacks); // pi i / stacks
        for (std::uint32_t j = 0; j <= slices; ++j) {
            const glm::dvec2 phi = turn(j, slices);
            const glm::dvec3 normal(theta.y * phi.x, theta.x, -(theta.y * phi.y));
            add_vertex(mesh, shape.radius * normal, normal);
        }
    }
    const index_t row = slices + 1;
    for (index_t i = 0; i < stacks; ++i) {
        poll.step(2 * std::size_t{slices});
        for (index_t j = 0; j < slices; ++j) {
            const index_t a = i * row + j; // (i, j)
            const index_t b = a + row;     // (i+1, j)
            const index_t c = b + 1;       // (i+1, j+1)
            const index_t d = a + 1;       // (i, j+1)
            if (i + 1 < stacks) {
                add_triangle(mesh, a, b, c);
            }
            if (i > 0) {
                add_triangle(mesh, a, c, d);
            }
        }
    }
    return mesh;
}

mesh_data build_box(const protocol::box& shape, const stop_predicate& /*twelve triangles*/) {
    struct face {
        glm::dvec3 normal, u, v; // u x v = normal, so the corners below run counter-clockwise
    };
    static constexpr face faces[] = {
        {{1, 0, 0}, {0, 0, -1}, {0, 1, 0}}, {{-1, 0, 0}, {0, 0, 1}, {0, 1, 0}},
        {{0, 1, 0}, {1, 0, 0}, {0, 0, -1}}, {{0, -1, 0}, {1, 0, 0}, {0, 0, 1}},
        {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}},  {{0, 0, -1}, {-1, 0, 0}, {0, 1, 0}},
    };
    static constexpr double corners[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
    const glm::dvec3 half = shape.size / 2.0;
    mesh_data mesh;
    reserve(mesh, shape);
    for (const face& f : faces) {
        const index_t first = next_index(mesh);
        for (const auto& corner : corners) {
            // Every component is exactly 0 or +-1 before the product, so shared edges of
            // neighbouring faces have bit-identical positions.
            add_vertex(mesh, half * (f.normal + corner[0] * f.u + corner[1] * f.v), f.normal);
        }
        add_triangle(mesh, first, first + 1, first + 2);
        add_triangle(mesh, first, first + 2, first + 3);
    }
    return mesh;
}

mesh_data build_plane(const protocol::plane& shape, const stop_predicate& should_stop) {
    stop_poll poll(should_stop);
    const std::uint32_t nx = shape.divisions_x;
    const std::uint32_t nz = shape.divisions_z;
    const glm::dvec2 half = shape.size / 2.0;
    mesh_data mesh;
    reserve(mesh, shape);
    for (std::uint32_t b = 0; b <= nz; ++b) {
        poll.step(std::size_t{nx} + 1);
        const double z = half.y * centred_fraction(b, nz);
        for (std::uint32_t a = 0; a <= nx; ++a) {
            add_vertex(mesh, {half.x * centred_fraction(a, nx), 0, z}, {0, 1, 0});
        }
    }
    const index_t row = nx + 1;
    for (index_t b = 0; b < nz; ++b) {
        poll.step(2 * std::size_t{nx});
        for (index_t a = 0; a < nx; ++a) {
            const index_t v00 = b * row + a;
            const index_t v10 = v00 + 1;   // (a+1, b)
            const index_t v01 = v00 + row; // (a, b+1)
            const index_t v11 = v01 + 1;   // (a+1, b+1)
            // x cross z is -y, so counter-clockwise seen from +y runs from +z towards +x.
            add_triangle(mesh, v00, v01, v11);
            add_triangle(mesh, v00, v11, v10);
        }
    }
    return mesh;
}

mesh_data build_cylinder(const protocol::cylinder& shape, const stop_predicate& should_stop) {
    stop_poll poll(should_stop);
    const std::uint32_t slices = shape.slices;
    const std::uint32_t stacks = shape.stacks;
    const double r = shape.radius;
    const double half = shape.height / 2;
    mesh_data mesh;
    reserve(mesh, shape);
    for (std::uint32_t i = 0; i <= stacks; ++i) {
        poll.step(std::size_t{slices} + 1);
        const double y = half * centred_fraction(i, stacks);
        for (std::uint32_t j = 0; j <= slices; ++j) {
            const glm::dvec2 phi = turn(j, slices);
            add_vertex(mesh, {r * phi.x, y, -(r * phi.y)}, {phi.x, 0, -phi.y});
        }
    }
    add_side_grid(mesh, stacks, slices, /*apex_row=*/false, poll);
    if (shape.caps) {
        add_cap(mesh, r, -half, slices, false, poll);
        add_cap(mesh, r, half, slices, true, poll);
    }
    return mesh;
}

mesh_data build_cone(const protocol::cone& shape, const stop_predicate& should_stop) {
    stop_poll poll(should_stop);
    const std::uint32_t slices = shape.slices;
    const std::uint32_t stacks = shape.stacks;
    const double r = shape.radius;
    const double h = shape.height;
    const double half = h / 2;
    // The generator line from (r, -h/2) to (0, h/2) has outward normal (h, r) in the (radial, y)
    // half-plane; hypot keeps the length finite for any finite radius and height.
    const double slant = std::hypot(h, r);
    const double radial = h / slant;
    const double rise = r / slant;
    mesh_data mesh;
    reserve(mesh, shape);
    for (std::uint32_t i = 0; i <= stacks; ++i) {
        poll.step(std::size_t{slices} + 1);
        const double y = half * centred_fraction(i, stacks);
        const double ring =
            r * (static_cast<double>(stacks - i) / static_cast<double>(stacks)); // 0 at the apex
        for (std::uint32_t j = 0; j <= slices; ++j) {
            const glm::dvec2 phi = turn(j, slices);
            add_vertex(mesh, {ring * phi.x, y, -(ring * phi.y)},
                       {radial * phi.x, rise, -(radial * phi.y)});
        }
    }
    add_side_grid(mesh, stacks, slices, /*apex_row=*/true, poll);
    if (shape.cap) {
        add_cap(mesh, r, -half, slices, false, poll);
    }
    return mesh;
}

mesh_data build_torus(const protocol::torus& shape, const stop_predicate& should_stop) {
    stop_poll poll(should_stop);
    const std::uint32_t slices = fixed_count(shape.slices);
    const std::uint32_t stacks = fixed_count(shape.stacks);
    const double major = shape.major_radius;
    const double minor = shape.minor_radius;
    mesh_data mesh;
    reserve(mesh, shape);
    for (std::uint32_t i = 0; i <= slices; ++i) {
        poll.step(std::size_t{stacks} + 1);
        const glm::dvec2 phi = turn(i, slices);
        for (std::uint32_t j = 0; j <= stacks; ++j) {
            const glm::dvec2 psi = turn(j, stacks);
            const double ring = major + minor * psi.x;
            add_vertex(mesh, {ring * phi.x, minor * psi.y, -(ring * phi.y)},
                       {psi.x * phi.x, psi.y, -(psi.x * phi.y)});
        }
    }
    const index_t row = stacks + 1;
    for (index_t i = 0; i < slices; ++i) {
        poll.step(2 * std::size_t{stacks});
        for (index_t j = 0; j < stacks; ++j) {
            const index_t a = i * row + j; // (i, j)
            const index_t b = a + row;     // (i+1, j)
            const index_t c = b + 1;       // (i+1, j+1)
            const index_t d = a + 1;       // (i, j+1)
            add_triangle(mesh, a, b, c);
            add_triangle(mesh, a, c, d);
        }
    }
    return mesh;
}

mesh_data build_teapot(const protocol::teapot& shape, const stop_predicate& should_stop) {
    stop_poll poll(should_stop);
    const std::uint32_t n = fixed_count(shape.subdivisions);
    mesh_data mesh;
    reserve(mesh, shape);
    const index_t row = n + 1;
    for (std::size_t p = 0; p < renderer::teapot_data::patch_count; ++p) {
        const teapot::control_net& net = teapot::patch(p);
        const std::array<glm::dvec3, 4> first_row = net[0];
        const std::array<glm::dvec3, 4> last_row = net[3];
        const std::array<glm::dvec3, 4> first_column{net[0][0], net[1][0], net[2][0], net[3][0]};
        const std::array<glm::dvec3, 4> last_column{net[0][3], net[1][3], net[2][3], net[3][3]};
        const auto is_point = [](const std::array<glm::dvec3, 4>& c) {
            return c[1] == c[0] && c[2] == c[0] && c[3] == c[0];
        };
        const index_t base = next_index(mesh);
        for (std::uint32_t i = 0; i <= n; ++i) {
            poll.step(row);
            const double v = double(i) / double(n);
            for (std::uint32_t j = 0; j <= n; ++j) {
                const double u = double(j) / double(n);
                const teapot::patch_derivatives d = teapot::derivatives(p, u, v);
                glm::dvec3 position = d.position;
                if (i == 0 || i == n) {
                    position = edge_point(i == 0 ? first_row : last_row, j, n);
                } else if (j == 0 || j == n) {
                    position = edge_point(j == 0 ? first_column : last_column, i, n);
                }
                add_vertex(mesh, teapot::to_object_space(position, shape.size),
                           teapot::normal_to_object_space(teapot::normal(d, u, v)));
            }
        }
        // Only the knob's and the bottom's first rows collapse; the columns are handled alike.
        const bool first_row_point = is_point(first_row);
        const bool last_row_point = is_point(last_row);
        const bool first_column_point = is_point(first_column);
        const bool last_column_point = is_point(last_column);
        for (index_t i = 0; i < n; ++i) {
            poll.step(2 * std::size_t{n});
            for (index_t j = 0; j < n; ++j) {
                const index_t a = base + i * row + j; // (i, j)
                const index_t b = a + 1;              // (i, j+1)
                const index_t d = a + row;            // (i+1, j)
                const index_t c = d + 1;              // (i+1, j+1)
                // (i, j) (i, j+1) (i+1, j+1): zero area when row i or column j+1 is a point.
                if (!(i == 0 && first_row_point) && !(j + 1 == n && last_column_point)) {
                    add_triangle(mesh, a, b, c);
                }
                // (i, j) (i+1, j+1) (i+1, j): zero area when row i+1 or column j is a point.
                if (!(i + 1 == n && last_row_point) && !(j == 0 && first_column_point)) {
                    add_triangle(mesh, a, c, d);
                }
            }
        }
    }
    return mesh;
}

} // namespace halfway::renderer
