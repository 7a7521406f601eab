#include <halfway/protocol/limits.hpp>
#include <halfway/protocol/mesh_size.hpp>

namespace halfway::protocol {

static_assert(automatic_tessellation{}.max_tessellation == limits{}.max_tessellation,
              "an \"auto\" built in code defaults to the default limit");

namespace {

// Overflow-checked arithmetic on counts: a scene may declare slices = 4294967295 and must get
// too_large, never a wrapped small number.
struct checked {
    std::optional<std::uint64_t> value;

    friend checked operator+(checked a, checked b) {
        std::uint64_t sum = 0;
        if (!a.value || !b.value || __builtin_add_overflow(*a.value, *b.value, &sum)) {
            return {std::nullopt};
        }
        return {sum};
    }
    friend checked operator*(checked a, checked b) {
        std::uint64_t product = 0;
        if (!a.value || !b.value || __builtin_mul_overflow(*a.value, *b.value, &product)) {
            return {std::nullopt};
        }
        return {product};
    }
    friend checked operator-(checked a, checked b) {
        if (!a.value || !b.value || *b.value > *a.value) {
            return {std::nullopt};
        }
        return {*a.value - *b.value};
    }
};

checked n(std::uint64_t v) {
    return {v};
}

checked cells(grid_size g) {
    return n(g.slices) * n(g.stacks);
}

std::optional<mesh_size> make(checked vertices, checked triangles) {
    if (!vertices.value || !triangles.value) {
        return std::nullopt;
    }
    return mesh_size{*vertices.value, *triangles.value};
}

// (stacks + 1) x (slices + 1): a grid with the seam column duplicated, as the sphere of
// docs/protocol.md section 2 defines it; the same layout serves cylinder, cone and torus sides.
checked grid_vertices(std::uint64_t slices, std::uint64_t stacks) {
    return (n(stacks) + n(1)) * (n(slices) + n(1));
}

template <typename Primitive>
grid_size worst_case(const Primitive& shape) {
    const automatic_tessellation* automatic = automatic_of(shape);
    if (automatic == nullptr) {
        return {*shape.slices.fixed(), *shape.stacks.fixed()};
    }
    const bool auto_slices = shape.slices.is_automatic();
    const bool auto_stacks = shape.stacks.is_automatic();
    std::uint32_t slices = shape.slices.fixed().value_or(auto_slices_bound);
    std::uint32_t stacks = shape.stacks.fixed().value_or(auto_stacks_bound);
    const std::uint64_t most = automatic->max_tessellation;
    const auto halves = [](bool is_auto, std::uint32_t count, std::uint32_t minimum) {
        return is_auto && count / 2 >= minimum;
    };
    while (std::uint64_t{slices} * stacks > most &&
           (halves(auto_slices, slices, Primitive::min_slices) ||
            halves(auto_stacks, stacks, Primitive::min_stacks))) {
        if (halves(auto_slices, slices, Primitive::min_slices)) {
            slices /= 2;
        }
        if (halves(auto_stacks, stacks, Primitive::min_stacks) &&
            std::uint64_t{slices} * stacks > most) {
            stacks /= 2;
        }
    }
    return {slices, stacks};
}

std::optional<mesh_size> size_of(const sphere& s) {
    const grid_size g = worst_case(s);
    return make(grid_vertices(g.slices, g.stacks), n(2) * n(g.slices) * (n(g.stacks) - n(1)));
}

std::optional<mesh_size> size_of(const box&) {
    return mesh_size{24, 12};
}

std::optional<mesh_size> size_of(const plane& p) {
    return make((n(p.divisions_x) + n(1)) * (n(p.divisions_z) + n(1)),
                n(2) * n(p.divisions_x) * n(p.divisions_z));
}

// A cap: a centre vertex and slices + 1 rim vertices (seam duplicated), slices triangles.
checked cap_vertices(std::uint64_t slices) {
    return n(slices) + n(2);
}

std::optional<mesh_size> size_of(const cylinder& c) {
    const checked caps = n(c.caps ? 2 : 0);
    return make(grid_vertices(c.slices, c.stacks) + caps * cap_vertices(c.slices),
                n(2) * n(c.slices) * n(c.stacks) + caps * n(c.slices));
}

std::optional<mesh_size> size_of(const cone& c) {
    // The apex row of quads loses one zero-area triangle each, like the sphere's poles.
    const checked caps = n(c.cap ? 1 : 0);
    return make(grid_vertices(c.slices, c.stacks) + caps * cap_vertices(c.slices),
                n(c.slices) * (n(2) * n(c.stacks) - n(1)) + caps * n(c.slices));
}

std::optional<mesh_size> size_of(const torus& t) {
    const grid_size g = worst_case(t);
    return make(grid_vertices(g.slices, g.stacks), n(2) * n(g.slices) * n(g.stacks));
}

std::uint32_t teapot_worst_case(const teapot& t) {
    if (const auto fixed = t.subdivisions.fixed()) {
        return *fixed;
    }
    std::uint32_t subdivisions = auto_subdivisions_bound;
    while (32 * std::uint64_t{subdivisions} * subdivisions >
               t.subdivisions.automatic()->max_tessellation &&
           subdivisions / 2 >= teapot::min_subdivisions) {
        subdivisions /= 2;
    }
    return subdivisions;
}

// 32 patches of (n + 1)^2 vertices and 2 n^2 triangles, less the n of zero area in each of the
// 8 patches with a collapsed edge (primitives.hpp, build_teapot).
std::optional<mesh_size> size_of(const teapot& t) {
    const std::uint64_t s = teapot_worst_case(t);
    return make(n(32) * (n(s) + n(1)) * (n(s) + n(1)), n(64) * n(s) * n(s) - n(8) * n(s));
}

std::optional<mesh_size> size_of(const explicit_mesh& m) {
    checked corners = n(0);
    checked triangles = n(0);
    for (std::uint32_t face : m.face_sizes) {
        corners = corners + n(face);
        triangles = triangles + (n(face) - n(2));
    }
    // Flat mode gives every face its own copies of its corners.
    return make(m.mode == normals_mode::flat ? corners : n(m.vertex_count()), triangles);
}

} // namespace

grid_size most_auto_may_choose(const sphere& shape) {
    return worst_case(shape);
}

grid_size most_auto_may_choose(const torus& shape) {
    return worst_case(shape);
}

std::uint32_t most_auto_may_choose(const teapot& shape) {
    return teapot_worst_case(shape);
}

std::optional<mesh_size> drawn_size(const mesh& shape) {
    return std::visit([](const auto& s) { return size_of(s); }, shape);
}

std::optional<std::uint64_t> tessellation(const mesh& shape) {
    struct visitor {
        checked operator()(const sphere& s) const { return cells(worst_case(s)); }
        checked operator()(const cylinder& c) const { return n(c.slices) * n(c.stacks); }
        checked operator()(const cone& c) const { return n(c.slices) * n(c.stacks); }
        checked operator()(const torus& t) const { return cells(worst_case(t)); }
        checked operator()(const teapot& t) const {
            return n(32) * n(teapot_worst_case(t)) * n(teapot_worst_case(t));
        }
        checked operator()(const plane& p) const { return n(p.divisions_x) * n(p.divisions_z); }
        checked operator()(const box&) const { return n(0); }
        checked operator()(const explicit_mesh&) const { return n(0); }
    };
    return std::visit(visitor{}, shape).value;
}

} // namespace halfway::protocol
