// renderer/geometry/draw_rules.hpp: which shapes are closed and outward-wound (checked on the
// meshes build_mesh makes, edge by edge), when an object's back faces are culled and with which
// winding, and when a scene needs no depth test. No GL: scene_renderer_test checks the pixels.

#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/geometry/camera_matrices.hpp>
#include <halfway/renderer/geometry/draw_rules.hpp>
#include <halfway/renderer/geometry/mesh_builder.hpp>

#include <gtest/gtest.h>

#include <array>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

namespace {

namespace protocol = halfway::protocol;
namespace renderer = halfway::renderer;

protocol::scene parse(const std::string& text) {
    auto parsed = protocol::parse_scene(text);
    if (!parsed.value) {
        ADD_FAILURE() << "the test scene does not parse: " << text;
        return {};
    }
    return *parsed.value;
}

protocol::mesh mesh_of(const std::string& json) {
    const auto scene = parse(R"({"objects": [{"mesh": )" + json + "}]}");
    return scene.objects.empty() ? protocol::mesh{} : scene.objects.front().shape;
}

using point = std::tuple<double, double, double>;

point key(const glm::dvec3& p) {
    return {p.x, p.y, p.z};
}

// Closed: every directed edge (by position: seams repeat vertices) is matched by exactly one
// edge running the other way, and none is run twice the same way. Zero-area triangles (a
// sphere's pole, a cone's apex) take part like any other.
bool closed_by_position(const renderer::mesh_data& mesh) {
    std::map<std::pair<point, point>, int> directed;
    for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
        for (int e = 0; e < 3; ++e) {
            const point a = key(mesh.positions[mesh.indices[t + e]]);
            const point b = key(mesh.positions[mesh.indices[t + (e + 1) % 3]]);
            if (a != b) {
                ++directed[{a, b}];
            }
        }
    }
    for (const auto& [edge, count] : directed) {
        const auto reverse = directed.find({edge.second, edge.first});
        if (count != 1 || reverse == directed.end() || reverse->second != 1) {
            return false;
        }
    }
    return !directed.empty();
}

// Outward: each triangle's counter-clockwise normal agrees with the surface normals of its
// corners (the mesh's own, which point out of the solid).
bool wound_outward(const renderer::mesh_data& mesh) {
    for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
        const glm::dvec3& a = mesh.positions[mesh.indices[t]];
        const glm::dvec3& b = mesh.positions[mesh.indices[t + 1]];
        const glm::dvec3& c = mesh.positions[mesh.indices[t + 2]];
        const glm::dvec3 face = glm::cross(b - a, c - a);
        const glm::dvec3 normals = mesh.normals[mesh.indices[t]] +
                                   mesh.normals[mesh.indices[t + 1]] +
                                   mesh.normals[mesh.indices[t + 2]];
        if (glm::dot(face, normals) < 0) {
            return false;
        }
    }
    return true;
}

TEST(DrawRules, ClosedOutwardShapesAreClosedAndOutwardAsBuilt) {
    for (const char* shape : {R"({"sphere": {}})", R"({"sphere": {"slices": 3, "stacks": 2}})",
                              R"({"sphere": {"radius": 0.25, "slices": 64, "stacks": 33}})",
                              R"({"box": {}})", R"({"box": {"size": [2, 0.5, 0.001]}})",
                              R"({"torus": {}})", R"({"torus": {"slices": 3, "stacks": 3}})",
                              R"({"cylinder": {}})", R"({"cylinder": {"slices": 3, "stacks": 5}})",
                              R"({"cone": {}})", R"({"cone": {"slices": 100, "stacks": 7}})"}) {
        const protocol::mesh mesh = mesh_of(shape);
        ASSERT_TRUE(renderer::is_closed_outward(mesh)) << shape;
        const renderer::mesh_data built = renderer::build_mesh(mesh);
        EXPECT_TRUE(closed_by_position(built)) << shape;
        EXPECT_TRUE(wound_outward(built)) << shape;
    }
}

TEST(DrawRules, OpenShapesAreNotClosed) {
    for (const char* shape : {R"({"plane": {}})", R"({"cylinder": {"caps": false}})",
                              R"({"cone": {"cap": false}})", R"({"teapot": {"subdivisions": 4}})",
                              R"({"positions": [0,0,0, 1,0,0, 0,1,0, 0,0,1],
              "faces": [[0,2,1], [0,1,3], [0,3,2], [1,2,3]]})"}) {
        const protocol::mesh mesh = mesh_of(shape);
        EXPECT_FALSE(renderer::is_closed_outward(mesh)) << shape;
        EXPECT_FALSE(renderer::is_convex_solid(mesh)) << shape;
    }
    // The tetrahedron above is closed, but an explicit mesh's closedness is not checked: it
    // keeps its back faces. The open shapes really are open:
    for (const char* shape :
         {R"({"plane": {}})", R"({"cylinder": {"caps": false}})", R"({"cone": {"cap": false}})",
          R"({"teapot": {"subdivisions": 4}})"}) {
        EXPECT_FALSE(closed_by_position(renderer::build_mesh(mesh_of(shape)))) << shape;
    }
}

TEST(DrawRules, OnlyARingTorusIsClosedOutwardAndNoTorusIsConvex) {
    EXPECT_TRUE(renderer::is_closed_outward(mesh_of(R"({"torus": {}})")));
    EXPECT_FALSE(renderer::is_convex_solid(mesh_of(R"({"torus": {}})")));
    EXPECT_FALSE(renderer::is_closed_outward(
        mesh_of(R"({"torus": {"major_radius": 0.5, "minor_radius": 0.5}})")));
    EXPECT_FALSE(renderer::is_closed_outward(
        mesh_of(R"({"torus": {"major_radius": 0.1, "minor_radius": 1}})")));
    for (const char* shape :
         {R"({"sphere": {}})", R"({"box": {}})", R"({"cylinder": {}})", R"({"cone": {}})"}) {
        EXPECT_TRUE(renderer::is_convex_solid(mesh_of(shape))) << shape;
    }
}

// The scene's view and projection matrices, as the renderer makes them.
struct scene_matrices {
    glm::dmat4 view;
    glm::dmat4 projection;
};

scene_matrices matrices_of(const protocol::scene& scene) {
    return {renderer::look_at(scene.view.eye, scene.view.at, scene.view.up),
            renderer::projection_matrix(scene.view,
                                        double(scene.image.width) / double(scene.image.height))};
}

// A built mesh's bounding box as the renderer finds it.
struct mesh_box {
    glm::dvec3 centre;
    glm::dvec3 half_extent;
};

mesh_box box_of(const renderer::mesh_data& mesh) {
    glm::dvec3 low(std::numeric_limits<double>::infinity());
    glm::dvec3 high = -low;
    for (const auto& p : mesh.positions) {
        low = glm::min(low, p);
        high = glm::max(high, p);
    }
    return {(low + high) / 2.0, (high - low) / 2.0};
}

// The plan for every object of a scene.
std::vector<renderer::object_draw> plan(const protocol::scene& scene) {
    const scene_matrices m = matrices_of(scene);
    std::vector<renderer::object_draw> draws;
    for (const auto& object : scene.objects) {
        const mesh_box b = box_of(renderer::build_mesh(object.shape));
        draws.push_back(renderer::plan_object_draw(object, b.centre, b.half_extent, m.view,
                                                   scene.view, m.projection));
    }
    return draws;
}

std::string one_object(const std::string& object, const std::string& camera = "{}") {
    return R"({"camera": )" + camera + R"(, "objects": [)" + object + "]}";
}

TEST(DrawRules, ASingleOpaqueSphereInViewIsCulledAndNeedsNoDepth) {
    const auto scene = parse(one_object(R"({"mesh": {"sphere": {}}})"));
    const auto draws = plan(scene);
    EXPECT_TRUE(draws[0].inside_depth_range);
    EXPECT_TRUE(draws[0].cull_back_faces);
    EXPECT_FALSE(draws[0].front_faces_clockwise);
    EXPECT_FALSE(renderer::needs_depth_test(scene, draws));
}

TEST(DrawRules, AMirrorTurnsTheFrontFacesClockwise) {
    for (const char* transform :
         {R"([{"scale": [-1, 1, 1]}])", R"([{"scale": [1, 1, -2]}])",
          R"([{"scale": [-1, -1, -1]}, {"rotate": {"angle": 40, "axis": [1, 1, 0]}}])"}) {
        const auto scene = parse(
            one_object(std::string(R"({"mesh": {"cone": {}}, "transform": )") + transform + "}"));
        const auto draws = plan(scene);
        EXPECT_TRUE(draws[0].cull_back_faces) << transform;
        EXPECT_TRUE(draws[0].front_faces_clockwise) << transform;
        EXPECT_FALSE(renderer::needs_depth_test(scene, draws)) << transform;
    }
    // Two mirrors make a rotation.
    const auto twice =
        parse(one_object(R"({"mesh": {"box": {}}, "transform": [{"scale": [-1, -1, 1]}]})"));
    EXPECT_FALSE(plan(twice)[0].front_faces_clockwise);
    // An orthographic window that runs right to left mirrors too (the parser keeps
    // left < right; the rule does not rely on it).
    auto flipped =
        parse(one_object(R"({"mesh": {"box": {}}})", R"({"projection": "orthographic"})"));
    std::swap(flipped.view.left, flipped.view.right);
    EXPECT_TRUE(plan(flipped)[0].front_faces_clockwise);
}

TEST(DrawRules, BackFacesStayWhereTheyCouldShow) {
    const struct {
        const char* why;
        std::string scene;
    } cases[] = {
        {"translucent",
         one_object(R"({"mesh": {"sphere": {}}, "material": {"diffuse": [1, 1, 1, 0.5]}})")},
        {"camera inside", one_object(R"({"mesh": {"sphere": {"radius": 5}}})")},
        {"cut by the near plane",
         one_object(R"({"mesh": {"box": {}}})", R"({"eye": [0, 0, 3], "near": 2.6})")},
        {"past the far plane",
         one_object(R"({"mesh": {"box": {}}})", R"({"eye": [0, 0, 3], "far": 3.2})")},
        {"behind the camera",
         one_object(R"({"mesh": {"sphere": {}}, "transform": [{"translate": [0, 0, 10]}]})")},
        {"flattened",
         one_object(R"({"mesh": {"sphere": {}}, "transform": [{"scale": [1, 1e-4, 1]}]})")},
        {"singular",
         one_object(R"({"mesh": {"sphere": {}}, "transform": [{"scale": [1, 0, 1]}]})")},
        {"open", one_object(R"({"mesh": {"cylinder": {"caps": false}}})")},
        {"a plane", one_object(R"({"mesh": {"plane": {}}})")},
        {"a spindle torus",
         one_object(R"({"mesh": {"torus": {"major_radius": 0.1, "minor_radius": 1}}})")},
        {"an explicit mesh",
         one_object(
             R"({"mesh": {"positions": [0,0,0, 1,0,0, 0,1,0, 0,0,1], "faces": [[0,2,1], [0,1,3], [0,3,2], [1,2,3]]}})")},
    };
    for (const auto& c : cases) {
        const auto scene = parse(c.scene);
        EXPECT_FALSE(plan(scene)[0].cull_back_faces) << c.why;
    }
}

TEST(DrawRules, DepthStaysWhereSomethingCanHideSomething) {
    const auto depth = [](const std::string& text) {
        const auto scene = parse(text);
        return renderer::needs_depth_test(scene, plan(scene));
    };
    // Nothing can hide anything.
    EXPECT_FALSE(depth(R"({"objects": []})"));
    EXPECT_FALSE(depth(one_object(R"({"mesh": {"plane": {}}})")));
    EXPECT_FALSE(depth(one_object(
        R"({"mesh": {"box": {}}, "transform": [{"rotate": {"angle": 30, "axis": [1, 1, 0]}}]})")));
    EXPECT_FALSE(
        depth(one_object(R"({"mesh": {"sphere": {}}, "material": {"diffuse": [1, 1, 1, 0.5]}})")));
    EXPECT_FALSE(
        depth(R"({"objects": [{"mesh": {"sphere": {}}, "material": {"diffuse": [1, 1, 1, 0.5]}},
                                       {"mesh": {"torus": {}}, "material": {"diffuse": [1, 0, 0, 0.2]}}]})"));
    // Something can.
    EXPECT_TRUE(
        depth(R"({"objects": [{"mesh": {"sphere": {}}, "transform": [{"translate": [-0.3, 0, 0]}]},
                                      {"mesh": {"sphere": {}}, "transform": [{"translate": [0.3, 0, 0]}]}]})"));
    EXPECT_TRUE(depth(one_object(R"({"mesh": {"torus": {}}})")));                 // not convex
    EXPECT_TRUE(depth(one_object(R"({"mesh": {"sphere": {"radius": 5}}})")));     // camera inside
    EXPECT_TRUE(depth(one_object(R"({"mesh": {"cylinder": {"caps": false}}})"))); // open
    EXPECT_TRUE(
        depth(R"({"objects": [{"mesh": {"sphere": {}}, "material": {"diffuse": [1, 1, 1, 0.5]}},
                                      {"mesh": {"box": {}}}]})")); // an opaque one writes depth
    EXPECT_TRUE(
        depth(one_object(R"({"mesh": {"sphere": {}}, "material": {"diffuse": [1, 1, 1, 0.5]}})",
                         R"({"eye": [0, 0, 3], "far": 3.5})"))); // reaches the far plane
}

} // namespace

namespace {

struct projected {
    std::optional<renderer::window_rect> bounds;
    // Every vertex of the built mesh in window coordinates (all in front of the eye here).
    std::vector<glm::dvec2> vertices;
};

// window_bounds of a one-object scene, and, to hold it against, each vertex of the built mesh
// projected on its own (the rasteriser's input, where window_bounds uses only the box).
projected project(const protocol::scene& scene) {
    const scene_matrices m = matrices_of(scene);
    const auto& object = scene.objects.front();
    const renderer::mesh_data mesh = renderer::build_mesh(object.shape);
    const mesh_box b = box_of(mesh);
    projected out;
    out.bounds = renderer::window_bounds(object, b.centre, b.half_extent, m.view, m.projection,
                                         scene.image.width, scene.image.height);
    for (const auto& p : mesh.positions) {
        const glm::dvec4 clip = m.projection * m.view * object.model * glm::dvec4(p, 1);
        out.vertices.emplace_back((clip.x / clip.w + 1) * 0.5 * scene.image.width,
                                  (clip.y / clip.w + 1) * 0.5 * scene.image.height);
    }
    return out;
}

// Every vertex inside the window lies in the rect with a pixel to spare on every side (the
// rect's edge may be the window's).
void expect_holds_every_vertex(const protocol::scene& scene, const projected& p) {
    ASSERT_TRUE(p.bounds);
    const renderer::window_rect& r = *p.bounds;
    for (const glm::dvec2& v : p.vertices) {
        if (v.x < 0 || v.y < 0 || v.x > scene.image.width || v.y > scene.image.height) {
            continue;
        }
        EXPECT_TRUE((r.x == 0 || v.x >= r.x + 1) && (r.y == 0 || v.y >= r.y + 1) &&
                    (r.x + r.width == int(scene.image.width) || v.x <= r.x + r.width - 1) &&
                    (r.y + r.height == int(scene.image.height) || v.y <= r.y + r.height - 1))
            << "vertex (" << v.x << ", " << v.y << ") outside " << r.x << " " << r.y << " "
            << r.width << " " << r.height;
    }
}

} // namespace

TEST(DrawRules, TheWindowBoundsHoldEveryVertexAndLeaveTheRestOut) {
    // A small sphere: a rect well inside the 512² window, holding every vertex.
    const auto small = parse(R"({"image": {"width": 512, "height": 512},
        "objects": [{"mesh": {"sphere": {"radius": 0.4, "slices": 64, "stacks": 32}}}]})");
    const projected sphere = project(small);
    expect_holds_every_vertex(small, sphere);
    EXPECT_GT(sphere.bounds->x, 0);
    EXPECT_LT(sphere.bounds->width, 300);
    EXPECT_LT(sphere.bounds->height, 300);
    // S1's unit sphere at distance 3 with fovy 45: the nearest face of its box (z = 1, 2 from
    // the eye) reaches 1 / (2 tan 22.5°) = 1.21 half windows from the centre, past the window's
    // edge, so the rect is the whole window (the sphere itself spans 0.85 of it).
    const auto s1 = parse(R"({"image": {"width": 512, "height": 512},
                              "objects": [{"mesh": {"sphere": {"slices": 64, "stacks": 32}}}]})");
    const projected unit = project(s1);
    ASSERT_TRUE(unit.bounds);
    EXPECT_EQ(*unit.bounds, (renderer::window_rect{0, 0, 512, 512}));
    // Across the left edge of a wide window: clipped to it, every vertex inside still held.
    const auto edge = parse(R"({"image": {"width": 160, "height": 96},
        "objects": [{"mesh": {"sphere": {"radius": 0.6}}, "transform": [{"translate": [-1.5, 0.4, 0]}]}]})");
    const projected across = project(edge);
    expect_holds_every_vertex(edge, across);
    EXPECT_EQ(across.bounds->x, 0);
    EXPECT_LT(across.bounds->width, 160);
    // Mirrored, squashed and turned; and under an orthographic camera.
    for (
        const char* object :
        {R"({"mesh": {"cone": {}}, "transform": [{"scale": [-0.3, 0.5, 2]}, {"rotate": {"angle": 70, "axis": [1, 1, 0]}}]})",
         R"({"mesh": {"torus": {}}, "transform": [{"translate": [0.6, -0.5, -4]}]})"}) {
        for (const char* camera : {"{}", R"({"projection": "orthographic"})"}) {
            const auto scene = parse(one_object(object, camera));
            const projected p = project(scene);
            expect_holds_every_vertex(scene, p);
        }
    }
    // Wholly out of view: an empty rect (nothing to draw, nothing drawn).
    const auto away =
        parse(one_object(R"({"mesh": {"box": {}}, "transform": [{"translate": [9, 0, 0]}]})"));
    const projected out = project(away);
    ASSERT_TRUE(out.bounds);
    EXPECT_TRUE(out.bounds->width == 0 || out.bounds->height == 0);
}

TEST(DrawRules, ABoxReachingBehindTheEyeMayCoverAnyPixel) {
    // The eye inside the sphere's box, and a box that passes beside and behind the eye: a
    // corner at or behind the eye plane, where projected corners no longer bound the image.
    for (
        const auto& [object, camera] : std::vector<std::pair<std::string, std::string>>{
            {R"({"mesh": {"sphere": {"radius": 2}}})", R"({"eye": [0, 0, 0.5], "at": [0, 0, -1]})"},
            {R"({"mesh": {"box": {"size": [0.2, 0.2, 8]}}, "transform": [{"translate": [0.5, 0, 0]}]})",
             "{}"},
        }) {
        const auto scene = parse(one_object(object, camera));
        EXPECT_FALSE(project(scene).bounds) << object;
    }
    // Coordinates near what double holds: any pixel, or the whole window, and never less.
    for (const char* scale : {"1e300", "1e308"}) {
        const auto huge =
            parse(one_object(std::string(R"({"mesh": {"box": {}}, "transform": [{"scale": [)") +
                             scale + ", " + scale + ", 1]}]}"));
        const auto bounds = project(huge).bounds;
        EXPECT_TRUE(!bounds || *bounds == (renderer::window_rect{0, 0, 512, 512})) << scale;
    }
}
