// libFuzzer target for `halfway import`'s reading of model files (tools/import/): the first
// byte picks the format (and --frame, --scale-to-unit), the rest is the file. Any bytes give
// either an import_error or a scene that the project's parser accepts, but for a limit
// (too_large: a model may be larger than the default limits allow, and the tool says so), with
// as many objects as the import reported. Assimp's readers run in this process here, without
// the child process and the rlimits the tool puts around them: a crash in a reader is found
// rather than contained. The corpus holds the models of tests/integration/cli/check_import.py.
//
// Each imported scene is also merged into the one mesh a model upload of POST /v1/meshes
// stores (merge_into_one_mesh, what halfway-import-worker writes): its text must be an
// explicit mesh that parse_mesh, the daemon's reader of that output, accepts (or refuses only
// for a size limit), with the scene's triangles.

#include "fuzz_check.hpp"

#include <halfway/protocol/mesh_store.hpp>
#include <halfway/protocol/parse.hpp>

#include <array>
#include <cstddef>
#include <cstdint>
#include <model_import.hpp>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    namespace protocol = halfway::protocol;
    namespace importer = halfway::importer;
    using halfway::fuzz::require;
    if (size == 0) {
        return 0;
    }
    static constexpr std::array<std::string_view, 6> formats{"obj", "ply",  "stl",
                                                             "off", "gltf", "glb"};
    importer::import_options options;
    options.frame = (data[0] & 0x10) != 0;
    options.scale_to_unit = (data[0] & 0x20) != 0;
    const std::string_view format = formats[(data[0] & 0x0f) % formats.size()];
    const std::string_view file(reinterpret_cast<const char*>(data + 1), size - 1);
    try {
        const auto imported = importer::import_model_memory(file, format, options);
        const auto merged = importer::merge_into_one_mesh(imported.scene);
        require(merged.objects == imported.summary.objects, "every object is merged");
        require(merged.triangles == imported.summary.triangles,
                "the merged mesh has the scene's triangles");
        const auto mesh = protocol::parse_mesh(merged.mesh.dump(), protocol::limits{});
        if (mesh.value) {
            require(protocol::facts_of(*mesh.value).triangles == merged.triangles,
                    "the stored mesh has the merged triangles");
        } else {
            for (const auto& fault : mesh.faults) {
                require(fault.code == protocol::error_code::too_large,
                        "a merged mesh is valid but for a limit");
            }
        }
        const auto parsed = protocol::parse_scene(imported.scene.dump());
        if (parsed.value) {
            require(parsed.value->objects.size() == imported.summary.objects,
                    "the scene has the objects the import reported");
        } else {
            for (const auto& fault : parsed.faults) {
                require(fault.code == protocol::error_code::too_large,
                        "an imported scene is valid but for a limit");
            }
        }
    } catch (const importer::import_error&) {
        // The model is refused with a reason: what the tool prints.
    }
    return 0;
}
