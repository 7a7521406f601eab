#include "model_import.hpp"

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <utility>
#include <vector>

namespace halfway::importer {
namespace {

using nlohmann::json;

constexpr std::string_view extensions = "obj ply stl off gltf glb";

// Assimp keeps single-precision floats. Writing one as the double it widens to would print
// 0.1f as 0.10000000149011612; its shortest float spelling read back as a double is the number
// the file wrote, and the scene text stays as short as the file's.
double file_number(float value) {
    std::array<char, 32> text{};
    const auto written = std::to_chars(text.data(), text.data() + text.size(), value);
    double result = 0;
    std::from_chars(text.data(), written.ptr, result);
    return result;
}

// A whole number as an integer ("1", not "1.0": JSON meshes are mostly such numbers).
json number_json(double value) {
    constexpr double exact_integers = 9007199254740992.0; // 2^53
    if (value == std::floor(value) && std::abs(value) < exact_integers) {
        return value == 0 ? json(0) : json(static_cast<std::int64_t>(value));
    }
    return value;
}

json colour_json(const aiColor4D& c, bool with_alpha) {
    json out = json::array({number_json(file_number(c.r)), number_json(file_number(c.g)),
                            number_json(file_number(c.b))});
    if (with_alpha) {
        out.push_back(number_json(std::clamp(file_number(c.a), 0.0, 1.0)));
    }
    return out;
}

json rgb_json(double r, double g, double b) {
    return json::array({number_json(r), number_json(g), number_json(b)});
}

std::optional<aiColor4D> material_colour(const aiMaterial& material, const char* key, unsigned type,
                                         unsigned index) {
    aiColor4D value;
    // A colour with a non-finite component is as good as absent: the scene has no spelling for
    // it (JSON has no NaN).
    if (material.Get(key, type, index, value) == aiReturn_SUCCESS && std::isfinite(value.r) &&
        std::isfinite(value.g) && std::isfinite(value.b) && std::isfinite(value.a)) {
        return value;
    }
    return std::nullopt;
}

std::optional<float> material_number(const aiMaterial& material, const char* key, unsigned type,
                                     unsigned index) {
    float value = 0;
    if (material.Get(key, type, index, value) == aiReturn_SUCCESS && std::isfinite(value)) {
        return value;
    }
    return std::nullopt;
}

// The most shininess the metallic-roughness mapping gives (roughness 0 would be infinite).
constexpr double most_mapped_shininess = 10000;

// docs/import.md, "Materials": metallic-roughness to Blinn-Phong.
json metallic_roughness_material(const aiMaterial& material) {
    aiColor4D base(1, 1, 1, 1);
    if (const auto c = material_colour(material, AI_MATKEY_BASE_COLOR)) {
        base = *c;
    } else if (const auto d = material_colour(material, AI_MATKEY_COLOR_DIFFUSE)) {
        base = *d;
    }
    const double metallic = std::clamp(
        double(material_number(material, AI_MATKEY_METALLIC_FACTOR).value_or(1)), 0.0, 1.0);
    const double roughness = std::clamp(
        double(material_number(material, AI_MATKEY_ROUGHNESS_FACTOR).value_or(1)), 0.0, 1.0);
    const double r = file_number(base.r), g = file_number(base.g), b = file_number(base.b);
    const double dielectric_reflectance = 0.04;
    auto mix = [&](double colour) {
        return dielectric_reflectance + (colour - dielectric_reflectance) * metallic;
    };
    const double alpha = roughness * roughness;
    const double shininess = alpha <= 0
                                 ? most_mapped_shininess
                                 : std::clamp(2 / (alpha * alpha) - 2, 0.0, most_mapped_shininess);
    json out;
    out["diffuse"] = json::array({r * (1 - metallic), g * (1 - metallic), b * (1 - metallic),
                                  number_json(std::clamp(file_number(base.a), 0.0, 1.0))});
    out["ambient"] = rgb_json(r * (1 - metallic), g * (1 - metallic), b * (1 - metallic));
    out["specular"] = rgb_json(mix(r), mix(g), mix(b));
    out["shininess"] = number_json(shininess);
    if (auto emission = material_colour(material, AI_MATKEY_COLOR_EMISSIVE)) {
        const double strength = material_number(material, AI_MATKEY_EMISSIVE_INTENSITY).value_or(1);
        out["emission"] =
            rgb_json(file_number(emission->r) * strength, file_number(emission->g) * strength,
                     file_number(emission->b) * strength);
    }
    return out;
}

// OBJ's Ka, Kd + d, Ks, Ns, Ke (and the same keys from PLY or OFF) are halfway's terms as they are.
json classic_material(const aiMaterial& material) {
    json out = json::object();
    if (const auto c = material_colour(material, AI_MATKEY_COLOR_AMBIENT)) {
        out["ambient"] = colour_json(*c, false);
    }
    if (auto c = material_colour(material, AI_MATKEY_COLOR_DIFFUSE)) {
        c->a = material_number(material, AI_MATKEY_OPACITY).value_or(1);
        out["diffuse"] = colour_json(*c, true);
    }
    if (const auto c = material_colour(material, AI_MATKEY_COLOR_SPECULAR)) {
        out["specular"] = colour_json(*c, false);
    }
    if (const auto c = material_colour(material, AI_MATKEY_COLOR_EMISSIVE)) {
        out["emission"] = colour_json(*c, false);
    }
    if (const auto s = material_number(material, AI_MATKEY_SHININESS)) {
        out["shininess"] = number_json(std::max(0.0, file_number(*s)));
    }
    return out;
}

bool is_metallic_roughness(const aiMaterial& material) {
    return material_number(material, AI_MATKEY_METALLIC_FACTOR).has_value() ||
           material_number(material, AI_MATKEY_ROUGHNESS_FACTOR).has_value();
}

glm::dmat4 to_glm(const aiMatrix4x4& m) {
    glm::dmat4 out(1.0);
    for (int row = 0; row < 4; ++row) {
        for (int column = 0; column < 4; ++column) {
            out[column][row] = file_number(m[row][column]);
        }
    }
    return out;
}

struct mesh_json {
    json value;
    std::uint64_t triangles = 0;
    std::vector<glm::dvec3> points; // for the bounds under each node's transform
};

mesh_json convert_mesh(const aiMesh& mesh, std::size_t max_face_vertices) {
    mesh_json out;
    json positions = json::array();
    out.points.reserve(mesh.mNumVertices);
    for (unsigned i = 0; i < mesh.mNumVertices; ++i) {
        const aiVector3D& p = mesh.mVertices[i];
        const glm::dvec3 point(file_number(p.x), file_number(p.y), file_number(p.z));
        if (!std::isfinite(point.x) || !std::isfinite(point.y) || !std::isfinite(point.z)) {
            throw import_error("mesh '" + std::string(mesh.mName.C_Str()) + "' has vertex " +
                               std::to_string(i) + " at a non-finite position");
        }
        positions.push_back(number_json(point.x));
        positions.push_back(number_json(point.y));
        positions.push_back(number_json(point.z));
        out.points.push_back(point);
    }
    bool all_triangles = true;
    json faces = json::array();
    json triangles = json::array();
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
        const aiFace& face = mesh.mFaces[f];
        if (face.mNumIndices < 3) {
            continue; // a point or a line Assimp left in a mixed mesh: nothing to shade
        }
        if (face.mNumIndices > max_face_vertices) {
            throw import_error("mesh '" + std::string(mesh.mName.C_Str()) + "' has a face of " +
                               std::to_string(face.mNumIndices) + " vertices, past " +
                               std::to_string(max_face_vertices));
        }
        out.triangles += face.mNumIndices - 2;
        all_triangles = all_triangles && face.mNumIndices == 3;
        json indices = json::array();
        for (unsigned k = 0; k < face.mNumIndices; ++k) {
            if (face.mIndices[k] >= mesh.mNumVertices) {
                throw import_error("mesh '" + std::string(mesh.mName.C_Str()) +
                                   "' has an index past its vertices");
            }
            indices.push_back(face.mIndices[k]);
            triangles.push_back(face.mIndices[k]);
        }
        faces.push_back(std::move(indices));
    }
    out.value["positions"] = std::move(positions);
    if (all_triangles) {
        out.value["triangles"] = std::move(triangles);
    } else {
        out.value["faces"] = std::move(faces);
    }
    // Normals only when every one is usable: the scene refuses a zero normal, and without
    // normals it computes smooth ones from Newell's face normals itself (docs/scene.md).
    if (mesh.HasNormals()) {
        json normals = json::array();
        bool usable = true;
        for (unsigned i = 0; i < mesh.mNumVertices && usable; ++i) {
            const aiVector3D& n = mesh.mNormals[i];
            const double x = file_number(n.x), y = file_number(n.y), z = file_number(n.z);
            usable = std::isfinite(x) && std::isfinite(y) && std::isfinite(z) &&
                     (x != 0 || y != 0 || z != 0);
            normals.push_back(number_json(x));
            normals.push_back(number_json(y));
            normals.push_back(number_json(z));
        }
        if (usable) {
            out.value["normals"] = std::move(normals);
        }
    }
    return out;
}

json matrix_json(const glm::dmat4& m) {
    json out = json::array();
    for (int column = 0; column < 4; ++column) {
        for (int row = 0; row < 4; ++row) {
            out.push_back(number_json(m[column][row])); // -0 written as 0
        }
    }
    return json{{"matrix", std::move(out)}};
}

struct placed_object {
    unsigned mesh_index;
    glm::dmat4 world;
    std::string node_name;
};

// Every (node, mesh) pair with the node's world transform, depth first, without recursion: a
// hostile file's node chain must not exhaust the stack.
std::vector<placed_object> place_meshes(const aiScene& scene, std::size_t max_objects) {
    std::vector<placed_object> placed;
    std::vector<std::pair<const aiNode*, glm::dmat4>> pending{{scene.mRootNode, glm::dmat4(1)}};
    std::size_t visited = 0;
    const std::size_t max_visits = 1u << 20;
    while (!pending.empty()) {
        auto [node, parent] = pending.back();
        pending.pop_back();
        if (++visited > max_visits) {
            throw import_error("the node hierarchy has more than " + std::to_string(max_visits) +
                               " nodes");
        }
        const glm::dmat4 world = parent * to_glm(node->mTransformation);
        for (unsigned i = 0; i < node->mNumMeshes; ++i) {
            if (node->mMeshes[i] >= scene.mNumMeshes) {
                throw import_error("node '" + std::string(node->mName.C_Str()) +
                                   "' names a mesh the file does not have");
            }
            placed.push_back({node->mMeshes[i], world, node->mName.C_Str()});
            if (placed.size() > max_objects) {
                throw import_error("the model places more than " + std::to_string(max_objects) +
                                   " meshes (the scene's max_objects)");
            }
        }
        for (unsigned c = node->mNumChildren; c-- > 0;) {
            pending.emplace_back(node->mChildren[c], world);
        }
    }
    return placed;
}

bool is_affine(const glm::dmat4& m) {
    return m[0][3] == 0 && m[1][3] == 0 && m[2][3] == 0 && m[3][3] == 1;
}

bool is_finite(const glm::dmat4& m) {
    for (int column = 0; column < 4; ++column) {
        for (int row = 0; row < 4; ++row) {
            if (!std::isfinite(m[column][row])) {
                return false;
            }
        }
    }
    return true;
}

std::map<unsigned, std::string> material_names(const aiScene& scene) {
    std::map<unsigned, std::string> names;
    std::set<std::string> taken;
    for (unsigned i = 0; i < scene.mNumMaterials; ++i) {
        std::string name = scene.mMaterials[i]->GetName().C_Str();
        if (name.empty()) {
            name = "material_" + std::to_string(i);
        }
        for (int suffix = 2; taken.count(name) != 0; ++suffix) {
            name =
                std::string(scene.mMaterials[i]->GetName().C_Str()) + "_" + std::to_string(suffix);
        }
        taken.insert(name);
        names[i] = name;
    }
    return names;
}

// STL, PLY and OFF have no material model: what Assimp reports for them are its own
// placeholders (white specular at shininess 0, which washes a surface out), and so is the
// material it makes up for an OBJ without MTL or a glTF mesh without one. Those objects get
// halfway's default material instead.
bool has_file_materials(const std::string& ext) {
    return ext == "obj" || ext == "gltf" || ext == "glb";
}

bool is_placeholder(const aiMaterial& material) {
    return std::string_view(material.GetName().C_Str()) == AI_DEFAULT_MATERIAL_NAME;
}

// The placed objects' box in world space and their triangles, holding every node transform
// to being finite and affine and the box to being drawable and finite.
struct placed_extent {
    glm::dvec3 low{std::numeric_limits<double>::infinity()};
    glm::dvec3 high{-std::numeric_limits<double>::infinity()};
    std::uint64_t triangles = 0;
};

placed_extent extent_of(const std::vector<placed_object>& placed,
                        const std::map<unsigned, mesh_json>& meshes) {
    placed_extent extent;
    for (const auto& object : placed) {
        if (!is_finite(object.world)) {
            throw import_error("node '" + object.node_name +
                               "' has a transform with a non-finite element");
        }
        if (!is_affine(object.world)) {
            throw import_error("node '" + object.node_name +
                               "' has a projective transform (its last row is not 0 0 0 1)");
        }
        const auto& mesh = meshes.at(object.mesh_index);
        if (mesh.triangles == 0) {
            continue;
        }
        extent.triangles += mesh.triangles;
        for (const auto& p : mesh.points) {
            const glm::dvec3 q(object.world * glm::dvec4(p, 1));
            extent.low = glm::min(extent.low, q);
            extent.high = glm::max(extent.high, q);
        }
    }
    if (extent.triangles == 0) {
        throw import_error("the model has no faces to draw (points and lines are not drawn)");
    }
    const glm::dvec3 size = extent.high - extent.low;
    if (!std::isfinite(size.x) || !std::isfinite(size.y) || !std::isfinite(size.z)) {
        throw import_error("the model's extent overflows a double");
    }
    return extent;
}

// The transform that centres the box on the origin and scales its largest side to 1 (the box
// follows), or the identity when the options do not ask for it.
glm::dmat4 unit_transform(const import_options& options, placed_extent& extent) {
    if (!options.scale_to_unit) {
        return glm::dmat4(1.0);
    }
    const glm::dvec3 size = extent.high - extent.low;
    const double largest = std::max({size.x, size.y, size.z});
    if (!(largest > 0)) {
        throw import_error("the model has no extent to scale to a unit");
    }
    const glm::dvec3 centre = (extent.low + extent.high) / 2.0;
    extent.low = (extent.low - centre) / largest;
    extent.high = (extent.high - centre) / largest;
    return glm::scale(glm::dmat4(1.0), glm::dvec3(1 / largest)) *
           glm::translate(glm::dmat4(1.0), -centre);
}

// The scene's objects, each with its mesh, its material's name where the file has materials,
// and its transform under `root`; the materials they use go into `used_materials`.
json objects_json(const aiScene& scene, const std::vector<placed_object>& placed,
                  const std::map<unsigned, mesh_json>& meshes, const glm::dmat4& root,
                  const std::string& ext, const std::map<unsigned, std::string>& names,
                  std::set<unsigned>& used_materials) {
    json objects = json::array();
    for (const auto& object : placed) {
        const auto& mesh = meshes.at(object.mesh_index);
        if (mesh.triangles == 0) {
            continue;
        }
        json entry{{"mesh", mesh.value}};
        const unsigned material_index = scene.mMeshes[object.mesh_index]->mMaterialIndex;
        if (has_file_materials(ext) && material_index < scene.mNumMaterials &&
            !is_placeholder(*scene.mMaterials[material_index])) {
            entry["material"] = names.at(material_index);
            used_materials.insert(material_index);
        }
        const glm::dmat4 model = root * object.world;
        if (!is_finite(model)) {
            throw import_error("scaling node '" + object.node_name +
                               "' to a unit overflows a double");
        }
        if (model != glm::dmat4(1.0)) {
            entry["transform"] = matrix_json(model);
        }
        objects.push_back(std::move(entry));
    }
    return objects;
}

// A camera that frames the box and a light that follows it: the bounding sphere of the box
// seen from in front, a little right and above, at the distance where a 45-degree view cone
// just holds it (with 5% to spare).
void add_frame(json& out, const placed_extent& extent) {
    const glm::dvec3 centre = (extent.low + extent.high) / 2.0;
    const double radius = std::max(glm::length(extent.high - extent.low) / 2, 1e-9);
    const double fovy = 45;
    const double distance = 1.05 * radius / std::sin(glm::radians(fovy / 2));
    const glm::dvec3 eye = centre + distance * glm::normalize(glm::dvec3(0.6, 0.45, 1.0));
    out["camera"] = {{"eye", {eye.x, eye.y, eye.z}},
                     {"at", {centre.x, centre.y, centre.z}},
                     {"up", {0, 1, 0}},
                     {"fovy", fovy},
                     {"near", (distance - radius) / 2},
                     {"far", 2 * (distance + radius)}};
    // Directional, in eye coordinates: it keeps lighting the side the camera sees.
    out["lights"] = json::array({{{"position", {0.4, 0.6, 1, 0}},
                                  {"frame", "eye"},
                                  {"ambient", {0.2, 0.2, 0.2}},
                                  {"diffuse", {1, 1, 1}},
                                  {"specular", {1, 1, 1}}}});
}

import_result convert(const aiScene& scene, const import_options& options, const std::string& ext) {
    if (scene.mRootNode == nullptr) {
        throw import_error("the model has no node hierarchy");
    }
    const auto placed = place_meshes(scene, options.max_objects);
    std::map<unsigned, mesh_json> meshes;
    for (const auto& object : placed) {
        if (meshes.count(object.mesh_index) == 0) {
            meshes.emplace(object.mesh_index, convert_mesh(*scene.mMeshes[object.mesh_index],
                                                           options.max_face_vertices));
        }
    }
    placed_extent extent = extent_of(placed, meshes);
    const glm::dmat4 root = unit_transform(options, extent);
    const auto names = material_names(scene);
    std::set<unsigned> used_materials;
    json out;
    out["objects"] = objects_json(scene, placed, meshes, root, ext, names, used_materials);
    json materials = json::object();
    for (const unsigned index : used_materials) {
        const aiMaterial& material = *scene.mMaterials[index];
        materials[names.at(index)] = is_metallic_roughness(material)
                                         ? metallic_roughness_material(material)
                                         : classic_material(material);
    }
    if (!materials.empty()) {
        out["materials"] = materials;
    }
    if (options.frame) {
        add_frame(out, extent);
    }
    const import_summary summary{out["objects"].size(), extent.triangles, used_materials.size()};
    return {std::move(out), summary};
}

std::string lower_extension(std::string_view path) {
    const auto dot = path.rfind('.');
    const auto slash = path.find_last_of('/');
    if (dot == std::string_view::npos || (slash != std::string_view::npos && dot < slash)) {
        return "";
    }
    std::string ext(path.substr(dot + 1));
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext;
}

void require_supported(const std::string& ext) {
    std::string_view rest = extensions;
    while (!rest.empty()) {
        const auto space = rest.find(' ');
        if (rest.substr(0, space) == ext) {
            return;
        }
        rest = space == std::string_view::npos ? std::string_view() : rest.substr(space + 1);
    }
    throw import_error(
        (ext.empty() ? std::string("a file without an extension") : "the format '." + ext + "'") +
        " is not one halfway imports (" + std::string(extensions) + ")");
}

// Shared vertices joined (OBJ and STL readers give every face corner its own vertex, which
// would make every surface faceted and the scene several times larger: vertices that differ
// in a normal stay apart, so hard edges the file drew stay hard), and the data structure
// checked before anything reads an index. Points and lines are skipped when the faces are
// read; a mesh of only those is left out.
constexpr unsigned read_flags = aiProcess_JoinIdenticalVertices | aiProcess_ValidateDataStructure;

const aiScene& checked(const aiScene* scene, Assimp::Importer& importer,
                       const import_options& options) {
    if (scene == nullptr) {
        throw import_error(importer.GetErrorString());
    }
    if ((scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0) {
        throw import_error("the file has no complete scene (Assimp marked it incomplete)");
    }
    // A face past the scene's max_face_vertices is cut into triangles rather than refused.
    for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
        const aiMesh& mesh = *scene->mMeshes[m];
        for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
            if (mesh.mFaces[f].mNumIndices > options.max_face_vertices) {
                scene = importer.ApplyPostProcessing(aiProcess_Triangulate);
                if (scene == nullptr) {
                    throw import_error(importer.GetErrorString());
                }
                return *scene;
            }
        }
    }
    return *scene;
}

// The column-major "matrix" of an object's transform; identity when it has none.
glm::dmat4 object_transform(const json& object) {
    glm::dmat4 m(1.0);
    if (const auto transform = object.find("transform"); transform != object.end()) {
        const json& elements = transform->at("matrix");
        for (int column = 0; column < 4; ++column) {
            for (int row = 0; row < 4; ++row) {
                m[column][row] = elements.at(std::size_t(column * 4 + row)).get<double>();
            }
        }
    }
    return m;
}

// The one mesh objects merge into, built object by object.
struct merged_mesh {
    bool all_have_normals = true;
    bool all_triangles = true;
    json positions = json::array();
    json normals = json::array();
    json indices = json::array(); // flat triangles, or one array per face
    std::uint64_t base = 0;       // the first vertex of the object being added
    std::uint64_t triangles = 0;

    // The object's positions placed by its transform.
    void add_positions(const json& points, const glm::dmat4& model, bool identity) {
        for (std::size_t i = 0; i + 2 < points.size(); i += 3) {
            if (identity) {
                positions.insert(positions.end(), points.begin() + std::ptrdiff_t(i),
                                 points.begin() + std::ptrdiff_t(i + 3));
                continue;
            }
            const glm::dvec3 p(model * glm::dvec4(points[i].get<double>(),
                                                  points[i + 1].get<double>(),
                                                  points[i + 2].get<double>(), 1));
            if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
                throw import_error("a vertex placed by its node's transform overflows a double");
            }
            positions.push_back(number_json(p.x));
            positions.push_back(number_json(p.y));
            positions.push_back(number_json(p.z));
        }
    }

    // The object's normals turned by its transform's normal matrix, while every object so far
    // has kept usable normals.
    void add_normals(const json& given, const glm::dmat4& model, bool identity) {
        const glm::dmat3 normal_matrix = glm::transpose(glm::inverse(glm::dmat3(model)));
        for (std::size_t i = 0; i + 2 < given.size() && all_have_normals; i += 3) {
            if (identity) {
                normals.insert(normals.end(), given.begin() + std::ptrdiff_t(i),
                               given.begin() + std::ptrdiff_t(i + 3));
                continue;
            }
            const glm::dvec3 n =
                normal_matrix * glm::dvec3(given[i].get<double>(), given[i + 1].get<double>(),
                                           given[i + 2].get<double>());
            const double length = glm::length(n);
            // A singular transform flattens the normals away: the renderer's own smooth
            // normals for the whole mesh then.
            all_have_normals = std::isfinite(length) && length > 0;
            normals.push_back(number_json(n.x / length));
            normals.push_back(number_json(n.y / length));
            normals.push_back(number_json(n.z / length));
        }
    }

    // One face of the object, its corners already offset by `base`; a mirroring transform
    // reverses its winding so that it still faces out.
    void add_face(std::vector<std::uint64_t> face, bool mirrored) {
        if (mirrored) {
            std::reverse(face.begin(), face.end());
        }
        triangles += face.size() - 2;
        if (all_triangles) {
            for (const std::uint64_t corner : face) {
                indices.push_back(corner);
            }
        } else {
            indices.push_back(std::move(face));
        }
    }

    void add_faces(const json& mesh, bool mirrored) {
        if (const auto flat = mesh.find("triangles"); flat != mesh.end()) {
            for (std::size_t i = 0; i + 2 < flat->size(); i += 3) {
                add_face({base + (*flat)[i].get<std::uint64_t>(),
                          base + (*flat)[i + 1].get<std::uint64_t>(),
                          base + (*flat)[i + 2].get<std::uint64_t>()},
                         mirrored);
            }
            return;
        }
        for (const json& face : mesh.at("faces")) {
            std::vector<std::uint64_t> corners;
            corners.reserve(face.size());
            for (const json& index : face) {
                corners.push_back(base + index.get<std::uint64_t>());
            }
            add_face(std::move(corners), mirrored);
        }
    }
};

} // namespace

mesh_import_result merge_into_one_mesh(const json& scene) {
    const json& objects = scene.at("objects");
    merged_mesh merged;
    for (const json& object : objects) {
        const json& mesh = object.at("mesh");
        merged.all_have_normals = merged.all_have_normals && mesh.contains("normals");
        merged.all_triangles = merged.all_triangles && mesh.contains("triangles");
    }
    mesh_import_result out;
    for (const json& object : objects) {
        const json& mesh = object.at("mesh");
        const glm::dmat4 model = object_transform(object);
        const bool identity = model == glm::dmat4(1.0);
        merged.add_positions(mesh.at("positions"), model, identity);
        if (merged.all_have_normals) {
            merged.add_normals(mesh.at("normals"), model, identity);
        }
        merged.add_faces(mesh, glm::determinant(glm::dmat3(model)) < 0);
        merged.base += mesh.at("positions").size() / 3;
        ++out.objects;
    }
    out.vertices = merged.base;
    out.triangles = merged.triangles;
    out.mesh["positions"] = std::move(merged.positions);
    out.mesh[merged.all_triangles ? "triangles" : "faces"] = std::move(merged.indices);
    if (merged.all_have_normals) {
        out.mesh["normals"] = std::move(merged.normals);
    }
    return out;
}

std::string_view supported_extensions() {
    return extensions;
}

import_result import_model_file(const std::string& path, const import_options& options) {
    require_supported(lower_extension(path));
    // Only the readers halfway documents, whatever the file's first bytes look like.
    Assimp::Importer importer;
    const std::string ext = lower_extension(path);
    return convert(checked(importer.ReadFile(path, read_flags), importer, options), options, ext);
}

import_result import_model_memory(std::string_view bytes, std::string_view format_hint,
                                  const import_options& options) {
    const std::string ext = lower_extension("." + std::string(format_hint));
    require_supported(ext);
    Assimp::Importer importer;
    return convert(
        checked(importer.ReadFileFromMemory(bytes.data(), bytes.size(), read_flags, ext.c_str()),
                importer, options),
        options, ext);
}

} // namespace halfway::importer
