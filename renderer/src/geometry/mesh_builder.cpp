#include "geometry/scaling.hpp"

#include <halfway/renderer/geometry/mesh_builder.hpp>
#include <halfway/renderer/geometry/primitives.hpp>
#include <halfway/renderer/geometry/triangulate.hpp>

#include <cfloat>
#include <limits>
#include <stdexcept>

namespace halfway::renderer {

namespace {

template <class... F>
struct overloaded : F... {
    using F::operator()...;
};
template <class... F>
overloaded(F...) -> overloaded<F...>;

constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();

struct kept_face {
    std::size_t first;  // offset of its indices in explicit_mesh::indices
    std::uint32_t size; // vertex count
    glm::dvec3 newell;  // in the mesh's scaled frame
    std::size_t first_triangle;
    std::size_t triangle_count;
};

// The frame the normals are computed in: every face's vertices relative to its own first
// vertex, all scaled by one power of two for the whole mesh, chosen so that the largest such
// difference lies in [1, 2). One scale for all faces keeps their Newell vectors comparable as
// area weights; a power of two keeps every bit; the range rules out overflow in the sums for
// any finite input, and underflow for any face larger than about 2^-500 of the largest one.
// Faces are re-centred on their own first vertex rather than the mesh on one centre, because a
// shared centre would round each difference to the ulp of the mesh's extent and so erase
// detail finer than that near the origin; this way a face keeps the precision of its own
// coordinates, wherever the mesh lies.
class normal_frame {
public:
    normal_frame(const std::vector<glm::dvec3>& positions, const protocol::explicit_mesh& shape)
        : positions_(positions) {
        double big = 0;
        for (const std::uint32_t v : shape.indices) {
            big = std::max(big, detail::max_abs(positions[v]));
        }
        if (!(big > 0)) {
            return; // every vertex at the origin: every face has zero area
        }
        // First below 2, so that no difference can overflow.
        coarse_ = -detail::exponent_of(big);
        double spread = 0;
        std::size_t first = 0;
        for (const std::uint32_t size : shape.face_sizes) {
            if (size == 0) {
                continue;
            }
            const glm::dvec3 origin = scaled(shape.indices[first]);
            for (std::uint32_t k = 1; k < size; ++k) {
                spread =
                    std::max(spread, detail::max_abs(scaled(shape.indices[first + k]) - origin));
            }
            first += size;
        }
        if (spread > 0) {
            fine_ = -detail::exponent_of(spread);
        }
    }

    // Vertex v relative to vertex origin, in the frame.
    glm::dvec3 relative(std::uint32_t v, std::uint32_t origin) const {
        return detail::ldexp(scaled(v) - scaled(origin), fine_);
    }

private:
    glm::dvec3 scaled(std::uint32_t v) const { return detail::ldexp(positions_[v], coarse_); }

    const std::vector<glm::dvec3>& positions_;
    int coarse_ = 0;
    int fine_ = 0;
};

// The faces that have area, with their Newell vectors and their triangles (in face-local
// corner numbers); a face of no area, or one ear clipping finds nothing in, is left out.
struct kept_faces {
    std::vector<kept_face> faces;
    std::vector<local_triangle> triangles;
};

// The mesh's indices and normals hold to its positions, or std::invalid_argument.
void check_explicit_mesh(const protocol::explicit_mesh& shape, std::size_t vertex_count) {
    std::size_t total = 0;
    for (const std::uint32_t size : shape.face_sizes) {
        total += size;
    }
    if (total != shape.indices.size()) {
        throw std::invalid_argument("explicit mesh: face sizes do not add up to the index count");
    }
    for (const std::uint32_t v : shape.indices) {
        if (v >= vertex_count) {
            throw std::invalid_argument("explicit mesh: index out of range");
        }
    }
    if (shape.normals && shape.normals->size() != shape.positions.size()) {
        throw std::invalid_argument("explicit mesh: not one normal per position");
    }
}

kept_faces keep_faces(const protocol::explicit_mesh& shape,
                      const std::vector<glm::dvec3>& positions, stop_poll& poll) {
    const normal_frame frame(positions, shape);
    kept_faces kept;
    std::vector<glm::dvec3> corners;  // in the normal frame
    std::vector<glm::dvec3> original; // as given, for triangulation
    std::size_t first = 0;
    for (const std::uint32_t size : shape.face_sizes) {
        poll.step(size);
        if (size < 3) {
            first += size; // no area; parse_scene never lets one through
            continue;
        }
        const std::uint32_t* idx = shape.indices.data() + first;
        double extent = 0;
        corners.resize(size);
        for (std::uint32_t k = 0; k < size; ++k) {
            corners[k] = frame.relative(idx[k], idx[0]);
            extent = std::max(extent, detail::max_abs(corners[k]));
        }
        const glm::dvec3 m = detail::newell_sum(size, [&](std::size_t k) { return corners[k]; });
        const double tolerance =
            zero_area_factor * static_cast<double>(size) * DBL_EPSILON * extent * extent;
        if (detail::max_abs(m) > tolerance) {
            const std::size_t before = kept.triangles.size();
            if (size == 3) {
                kept.triangles.push_back({0, 1, 2});
            } else {
                // The given coordinates, not the frame's: triangulate_polygon judges what
                // counts as straight by the rounding of their actual magnitude.
                original.resize(size);
                for (std::uint32_t k = 0; k < size; ++k) {
                    original[k] = positions[idx[k]];
                }
                const std::vector<local_triangle> split = triangulate_polygon(original, m);
                kept.triangles.insert(kept.triangles.end(), split.begin(), split.end());
            }
            if (kept.triangles.size() > before) {
                kept.faces.push_back({first, size, m, before, kept.triangles.size() - before});
            }
        }
        first += size;
    }
    return kept;
}

// Flat: each face's corners its own vertices, with the face's normal.
mesh_data flat_mesh(const protocol::explicit_mesh& shape, const std::vector<glm::dvec3>& positions,
                    const kept_faces& kept, stop_poll& poll) {
    mesh_data mesh;
    for (const kept_face& f : kept.faces) {
        poll.step(f.size);
        const glm::dvec3 normal = detail::safe_normalize(f.newell);
        const auto base = static_cast<std::uint32_t>(mesh.positions.size());
        for (std::uint32_t k = 0; k < f.size; ++k) {
            mesh.positions.push_back(positions[shape.indices[f.first + k]]);
            mesh.normals.push_back(normal);
        }
        for (std::size_t t = 0; t < f.triangle_count; ++t) {
            for (const std::uint32_t k : kept.triangles[f.first_triangle + t]) {
                mesh.indices.push_back(base + k);
            }
        }
    }
    return mesh;
}

// Smooth: a vertex per position that a kept face uses, its normal the given one or the sum of
// its faces' Newell vectors, each face's counted once.
mesh_data smooth_mesh(const protocol::explicit_mesh& shape,
                      const std::vector<glm::dvec3>& positions, const kept_faces& kept,
                      stop_poll& poll) {
    const std::size_t vertex_count = positions.size();
    const std::vector<kept_face>& faces = kept.faces;
    std::vector<glm::dvec3> sums(vertex_count, glm::dvec3(0.0));
    std::vector<std::uint32_t> last_face(vertex_count, none);
    std::vector<std::uint32_t> first_face(vertex_count, none);
    for (std::uint32_t fi = 0; fi < faces.size(); ++fi) {
        const kept_face& f = faces[fi];
        poll.step(f.size);
        for (std::uint32_t k = 0; k < f.size; ++k) {
            const std::uint32_t v = shape.indices[f.first + k];
            if (last_face[v] == fi) {
                continue;
            }
            last_face[v] = fi;
            if (first_face[v] == none) {
                first_face[v] = fi;
            }
            sums[v] += f.newell;
        }
    }
    mesh_data mesh;
    std::vector<std::uint32_t> remap(vertex_count, none);
    for (std::size_t v = 0; v < vertex_count; ++v) {
        poll.step();
        if (first_face[v] == none) {
            continue; // used by no kept face: not drawn
        }
        remap[v] = static_cast<std::uint32_t>(mesh.positions.size());
        mesh.positions.push_back(positions[v]);
        glm::dvec3 normal;
        if (shape.normals) {
            const std::vector<double>& given = *shape.normals;
            normal = detail::safe_normalize({given[3 * v], given[3 * v + 1], given[3 * v + 2]});
        } else {
            normal = detail::safe_normalize(sums[v]);
            if (normal == glm::dvec3(0.0)) {
                normal = detail::safe_normalize(faces[first_face[v]].newell);
            }
        }
        mesh.normals.push_back(normal);
    }
    for (const kept_face& f : faces) {
        for (std::size_t t = 0; t < f.triangle_count; ++t) {
            for (const std::uint32_t k : kept.triangles[f.first_triangle + t]) {
                mesh.indices.push_back(remap[shape.indices[f.first + k]]);
            }
        }
    }
    return mesh;
}

} // namespace

mesh_data build_explicit_mesh(const protocol::explicit_mesh& shape,
                              const stop_predicate& should_stop) {
    stop_poll poll(should_stop);
    const std::size_t vertex_count = shape.vertex_count();
    std::vector<glm::dvec3> positions(vertex_count);
    for (std::size_t v = 0; v < vertex_count; ++v) {
        positions[v] = {shape.positions[3 * v], shape.positions[3 * v + 1],
                        shape.positions[3 * v + 2]};
    }
    check_explicit_mesh(shape, vertex_count);
    const kept_faces kept = keep_faces(shape, positions, poll);
    return shape.mode == protocol::normals_mode::flat ? flat_mesh(shape, positions, kept, poll)
                                                      : smooth_mesh(shape, positions, kept, poll);
}

mesh_data build_mesh(const protocol::mesh& shape, const stop_predicate& should_stop) {
    return std::visit(
        [&](const auto& s) -> mesh_data {
            using kind = std::decay_t<decltype(s)>;
            if constexpr (std::is_same_v<kind, protocol::sphere>) {
                return build_sphere(s, should_stop);
            } else if constexpr (std::is_same_v<kind, protocol::box>) {
                return build_box(s, should_stop);
            } else if constexpr (std::is_same_v<kind, protocol::plane>) {
                return build_plane(s, should_stop);
            } else if constexpr (std::is_same_v<kind, protocol::cylinder>) {
                return build_cylinder(s, should_stop);
            } else if constexpr (std::is_same_v<kind, protocol::cone>) {
                return build_cone(s, should_stop);
            } else if constexpr (std::is_same_v<kind, protocol::torus>) {
                return build_torus(s, should_stop);
            } else if constexpr (std::is_same_v<kind, protocol::teapot>) {
                return build_teapot(s, should_stop);
            } else {
                return build_explicit_mesh(s, should_stop);
            }
        },
        shape);
}

} // namespace halfway::renderer
