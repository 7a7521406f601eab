#include "enum_names.hpp"

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/sha256.hpp>

#include <bit>
#include <cstdint>

namespace halfway::protocol {

namespace {

using json = nlohmann::json;

// -0 and 0 draw the same; the canonical form writes both as 0.
json number(double value) {
    return value == 0 ? 0.0 : value;
}

template <typename Vector>
json numbers(const Vector& v) {
    json out = json::array();
    for (int i = 0; i < Vector::length(); ++i) {
        out.push_back(number(v[i]));
    }
    return out;
}

json numbers(const std::vector<double>& values) {
    json out = json::array();
    for (double v : values) {
        out.push_back(number(v));
    }
    return out;
}

json to_json(const material& m) {
    return {{"ambient", numbers(m.ambient)},
            {"diffuse", numbers(m.diffuse)},
            {"specular", numbers(m.specular)},
            {"emission", numbers(m.emission)},
            {"shininess", number(m.shininess)}};
}

json to_json(const camera& c) {
    json out{
        {"eye", numbers(c.eye)},        {"at", numbers(c.at)},
        {"up", numbers(c.up)},          {"projection", name_of(projection_names, c.projection)},
        {"near", number(c.near_plane)}, {"far", number(c.far_plane)}};
    if (c.projection == projection_kind::perspective) {
        out["fovy"] = number(c.fovy);
    } else {
        out["left"] = number(c.left);
        out["right"] = number(c.right);
        out["bottom"] = number(c.bottom);
        out["top"] = number(c.top);
    }
    return out;
}

json to_json(const light& l) {
    json out{{"position", numbers(l.position)}, {"frame", name_of(frame_names, l.frame)},
             {"ambient", numbers(l.ambient)},   {"diffuse", numbers(l.diffuse)},
             {"specular", numbers(l.specular)}, {"attenuation", numbers(l.attenuation)}};
    if (l.spot) {
        out["spot"] = {{"direction", numbers(l.spot->direction)},
                       {"cutoff", number(l.spot->cutoff)},
                       {"exponent", number(l.spot->exponent)}};
    }
    return out;
}

// Appends `value` as `bytes` little-endian bytes.
void append_le(std::string& out, std::uint64_t value, int bytes) {
    for (int i = 0; i < bytes; ++i) {
        out += static_cast<char>((value >> (8 * i)) & 0xff);
    }
}

void append_numbers(std::string& out, const std::vector<double>& values) {
    append_le(out, values.size(), 8);
    for (double v : values) {
        append_le(out, std::bit_cast<std::uint64_t>(v == 0 ? 0.0 : v), 8);
    }
}

struct mesh_to_json {
    // content_hash's form: explicit meshes by their digest.
    bool digests = false;

    // "auto" stays "auto" (with its max_error): what is resolved from it belongs to the
    // renderer, whose version is in every ETag.
    // The max_tessellation an "auto" was parsed under is left out: it is the limits', not the
    // scene's.
    static json count(const tessellation_count& c) {
        return c.is_automatic() ? json("auto") : json(*c.fixed());
    }
    template <typename Primitive>
    static void tessellation(json& out, const Primitive& shape) {
        out["slices"] = count(shape.slices);
        out["stacks"] = count(shape.stacks);
        if (const automatic_tessellation* automatic = automatic_of(shape)) {
            out["max_error"] = number(automatic->max_error);
        }
    }
    json operator()(const sphere& s) const {
        json out{{"radius", number(s.radius)}};
        tessellation(out, s);
        return {{"sphere", out}};
    }
    json operator()(const box& b) const { return {{"box", {{"size", numbers(b.size)}}}}; }
    json operator()(const plane& p) const {
        return {
            {"plane", {{"size", numbers(p.size)}, {"divisions", {p.divisions_x, p.divisions_z}}}}};
    }
    json operator()(const cylinder& c) const {
        return {{"cylinder",
                 {{"radius", number(c.radius)},
                  {"height", number(c.height)},
                  {"slices", c.slices},
                  {"stacks", c.stacks},
                  {"caps", c.caps}}}};
    }
    json operator()(const cone& c) const {
        return {{"cone",
                 {{"radius", number(c.radius)},
                  {"height", number(c.height)},
                  {"slices", c.slices},
                  {"stacks", c.stacks},
                  {"cap", c.cap}}}};
    }
    json operator()(const torus& t) const {
        json out{{"major_radius", number(t.major_radius)},
                 {"minor_radius", number(t.minor_radius)}};
        tessellation(out, t);
        return {{"torus", out}};
    }
    json operator()(const teapot& t) const {
        json out{{"size", number(t.size)}, {"subdivisions", count(t.subdivisions)}};
        if (const automatic_tessellation* automatic = automatic_of(t)) {
            out["max_error"] = number(automatic->max_error);
        }
        return {{"teapot", out}};
    }
    json operator()(const explicit_mesh& m) const {
        if (digests) {
            return {{"sha256", mesh_digest(m)}};
        }
        json out{{"positions", numbers(m.positions)},
                 {"normals_mode", name_of(normals_mode_names, m.mode)}};
        if (m.normals) {
            out["normals"] = numbers(*m.normals);
        }
        // faces [[0,1,2],[2,3,0]] and triangles [0,1,2,2,3,0] draw the same triangles.
        const bool all_triangles = std::all_of(m.face_sizes.begin(), m.face_sizes.end(),
                                               [](std::uint32_t size) { return size == 3; });
        if (all_triangles) {
            out["triangles"] = m.indices;
        } else {
            json faces = json::array();
            std::size_t next = 0;
            for (std::uint32_t size : m.face_sizes) {
                faces.push_back(json(std::vector<std::uint32_t>(
                    m.indices.begin() + static_cast<std::ptrdiff_t>(next),
                    m.indices.begin() + static_cast<std::ptrdiff_t>(next + size))));
                next += size;
            }
            out["faces"] = std::move(faces);
        }
        return out;
    }
};

json to_json(const object& o, bool digests) {
    json matrix = json::array();
    for (int column = 0; column < 4; ++column) {
        for (int row = 0; row < 4; ++row) {
            matrix.push_back(number(o.model[column][row]));
        }
    }
    return {{"mesh", std::visit(mesh_to_json{digests}, o.shape)},
            {"material", to_json(o.surface)},
            {"transform", {{"matrix", std::move(matrix)}}}};
}

json canonical_json(const scene& value, bool digests) {
    json lights = json::array();
    for (const auto& l : value.lights) {
        lights.push_back(to_json(l));
    }
    json objects = json::array();
    for (const auto& o : value.objects) {
        objects.push_back(to_json(o, digests));
    }
    json output{{"compression", name_of(compression_names, value.output.compression)}};
    // The hash (digests) leaves the quality out: it changes only a lossy format's bytes, and the
    // ETag adds the quality such a format is encoded with (server::make_etag).
    if (value.output.quality && !digests) {
        output["quality"] = *value.output.quality;
    }
    return {{"image",
             {{"width", value.image.width},
              {"height", value.image.height},
              {"background", numbers(value.image.background)},
              {"samples", value.image.samples}}},
            {"camera", to_json(value.view)},
            {"shading", name_of(shading_names, value.shading)},
            {"model", name_of(model_names, value.model)},
            {"ambient", numbers(value.ambient)},
            {"lights", std::move(lights)},
            {"objects", std::move(objects)},
            {"output", std::move(output)}};
}

} // namespace

json canonical_json(const scene& value) {
    return canonical_json(value, false);
}

std::string canonical_text(const scene& value) {
    return canonical_json(value).dump();
}

std::string content_hash(const scene& value) {
    return "sha256:" + sha256_hex(canonical_json(value, true).dump());
}

std::string mesh_digest(const explicit_mesh& shape) {
    if (!shape.digest.empty()) {
        return shape.digest;
    }
    std::string bytes = "halfway explicit mesh 1";
    bytes.reserve(bytes.size() + 40 + 8 * shape.positions.size() +
                  4 * (shape.indices.size() + shape.face_sizes.size()) +
                  (shape.normals ? 8 * shape.normals->size() : 0));
    bytes += static_cast<char>(shape.mode);
    append_numbers(bytes, shape.positions);
    bytes += static_cast<char>(shape.normals ? 1 : 0);
    if (shape.normals) {
        append_numbers(bytes, *shape.normals);
    }
    append_le(bytes, shape.face_sizes.size(), 8);
    for (std::uint32_t size : shape.face_sizes) {
        append_le(bytes, size, 4);
    }
    append_le(bytes, shape.indices.size(), 8);
    for (std::uint32_t index : shape.indices) {
        append_le(bytes, index, 4);
    }
    return sha256_hex(bytes);
}

} // namespace halfway::protocol
