#pragma once

// Model files (OBJ + MTL, PLY, STL, OFF, glTF 2.0, GLB) read with Assimp and written as a halfway
// scene (docs/scene.md): one object per mesh and node that draws it, with the node's world
// transform, the file's normals where it has them, and its materials mapped to halfway's
// Blinn-Phong terms (docs/import.md). Assimp stays behind this header: nothing that includes it
// sees an Assimp type, so only the targets that link halfway_import link Assimp.

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>

namespace halfway::importer {

struct import_options {
    // A camera that sees the whole model and a light over the viewer's shoulder.
    bool frame = false;
    // The model centred on the origin with its largest extent 1.
    bool scale_to_unit = false;
    // The scene limits the output must meet (protocol::limits, docs/limits.md): a face with
    // more vertices is cut into triangles, more (node, mesh) pairs is an import_error.
    std::size_t max_face_vertices = 256;
    std::size_t max_objects = 1024;
};

// The model cannot be read or has nothing halfway can draw; what() says why, for a person.
class import_error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// What an import found, for the tool's summary line.
struct import_summary {
    std::uint64_t objects = 0;
    std::uint64_t triangles = 0; // after the scene's own fan triangulation of polygons
    std::uint64_t materials = 0;
};

struct import_result {
    nlohmann::json scene;
    import_summary summary;
};

// Reads the model at `path` (an OBJ's MTL files are found next to it). Throws import_error.
import_result import_model_file(const std::string& path, const import_options& options);

// The same from bytes in memory; `format_hint` is the file extension ("obj", "glb", ...). An
// OBJ read this way has no MTL files, a glTF no external buffers.
import_result import_model_memory(std::string_view bytes, std::string_view format_hint,
                                  const import_options& options);

// A model as ONE explicit mesh in the scene's mesh syntax (docs/scene.md), what a mesh upload
// (POST /v1/meshes with a model body, docs/import.md "As a mesh upload") stores: every object
// of the scene import_model_* makes, its transform applied to the positions (and, by the
// inverse transpose, to the normals; a mirroring transform's faces reversed so that they keep
// facing out), merged into one mesh. Materials are dropped: an uploaded mesh is geometry, a
// scene gives it a material. Normals are kept when every object has them, else left out for
// the renderer's smooth Newell normals. `triangles` when every face is one, else `faces`.
struct mesh_import_result {
    nlohmann::json mesh;
    std::uint64_t vertices = 0;
    std::uint64_t triangles = 0;
    std::uint64_t objects = 0; // the scene objects merged
};
mesh_import_result merge_into_one_mesh(const nlohmann::json& scene);

// The extensions import_model_* reads, lower case without the dot.
std::string_view supported_extensions();

} // namespace halfway::importer
