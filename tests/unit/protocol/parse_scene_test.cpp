// The parser against docs/scene.md: defaults, resolution, the strict integer rules, the
// SAX-level checks, fault collection and configurable limits. The corpus test covers one
// invalid scene per rule; these cover what a corpus file cannot say (values after parsing).

#include "test_scenes.hpp"

#include <halfway/protocol/mesh_size.hpp>

#include <gtest/gtest.h>

#include <string>

namespace {

namespace protocol = halfway::protocol;
using halfway::test::first_fault;
using halfway::test::parse_valid;

std::string with_objects(const std::string& rest) {
    return R"({"objects": [{"mesh": {"sphere": {}}}])" + (rest.empty() ? "" : ", " + rest) + "}";
}

TEST(ParseScene, SmallestSceneGetsEveryDefault) {
    const auto s = parse_valid(R"({"objects": [{"mesh": {"sphere": {}}}]})");
    EXPECT_EQ(s.image.width, 512u);
    EXPECT_EQ(s.image.height, 512u);
    EXPECT_EQ(s.image.samples, 1u);
    EXPECT_EQ(s.image.background, protocol::rgba(0, 0, 0, 1));
    EXPECT_EQ(s.view.eye, glm::dvec3(0, 0, 3));
    EXPECT_EQ(s.view.projection, protocol::projection_kind::perspective);
    EXPECT_EQ(s.view.fovy, 45);
    EXPECT_EQ(s.view.near_plane, 0.1);
    EXPECT_EQ(s.view.far_plane, 100);
    EXPECT_EQ(s.shading, protocol::shading_mode::vertex);
    EXPECT_EQ(s.model, protocol::lighting_model::blinn_phong);
    EXPECT_TRUE(s.lights.empty());
    ASSERT_EQ(s.objects.size(), 1u);
    const auto& sphere = std::get<protocol::sphere>(s.objects[0].shape);
    EXPECT_EQ(sphere.radius, 1);
    EXPECT_EQ(sphere.slices, 32u);
    EXPECT_EQ(sphere.stacks, 16u);
    EXPECT_EQ(s.objects[0].surface, protocol::material{}); // OpenGL's default material
    EXPECT_EQ(s.objects[0].model, glm::dmat4(1.0));
    EXPECT_EQ(s.output.compression, protocol::compression_preset::fast);
}

TEST(ParseScene, DefaultSceneIsTheClassicExample) {
    const auto s = parse_valid(protocol::default_scene_json());
    ASSERT_EQ(s.lights.size(), 1u);
    const auto& l = s.lights[0];
    EXPECT_EQ(l.position, glm::dvec4(1, 2, 3, 1));
    EXPECT_EQ(l.ambient, protocol::rgba(1, 0, 0, 1));
    EXPECT_EQ(l.diffuse, protocol::rgba(1, 0, 0, 1));
    EXPECT_EQ(l.specular, protocol::rgba(1, 0, 0, 1));
    ASSERT_EQ(s.objects.size(), 1u);
    const auto& gold = s.objects[0].surface;
    EXPECT_EQ(gold.ambient, protocol::rgba(0.2, 0.2, 0.2, 1));
    EXPECT_EQ(gold.diffuse, protocol::rgba(1, 0.8, 0, 1));
    EXPECT_EQ(gold.specular, protocol::rgba(1, 1, 1, 1));
    EXPECT_EQ(gold.shininess, 100);
    const auto& sphere = std::get<protocol::sphere>(s.objects[0].shape);
    EXPECT_EQ(sphere.slices, 64u);
    EXPECT_EQ(sphere.stacks, 32u);
}

TEST(ParseScene, OrthographicDefaultsFollowTheAspectRatio) {
    const auto s = parse_valid(with_objects(
        R"("image": {"width": 800, "height": 400}, "camera": {"projection": "orthographic"})"));
    EXPECT_EQ(s.view.left, -2);
    EXPECT_EQ(s.view.right, 2);
    EXPECT_EQ(s.view.bottom, -1);
    EXPECT_EQ(s.view.top, 1);
}

TEST(ParseScene, IntegersMayBeSpelledAsWholeFloats) {
    for (const char* width : {"640", "640.0", "6.4e2", "64e1"}) {
        const auto s =
            parse_valid(with_objects(std::string(R"("image": {"width": )") + width + "}"));
        EXPECT_EQ(s.image.width, 640u) << width;
    }
}

TEST(ParseScene, IntegerFieldsAreNeverTruncatedOrWrapped) {
    const auto at_width = [](const char* v) {
        return first_fault(with_objects(std::string(R"("image": {"width": )") + v + "}"));
    };
    EXPECT_EQ(at_width("512.5").code, protocol::error_code::wrong_type);
    EXPECT_EQ(at_width("\"512\"").code, protocol::error_code::wrong_type);
    EXPECT_EQ(at_width("-1").code, protocol::error_code::invalid_value);
    EXPECT_EQ(at_width("0").code, protocol::error_code::invalid_value);
    EXPECT_EQ(at_width("4294967808").code, protocol::error_code::too_large);
    EXPECT_EQ(at_width("1e30").code, protocol::error_code::too_large);
    EXPECT_EQ(at_width("18446744073709551616").code, protocol::error_code::too_large);
    EXPECT_EQ(at_width("true").code, protocol::error_code::wrong_type);
    EXPECT_EQ(at_width("512.5").pointer, "/image/width");
    // 2^32 + 512 wraps to 512 in a uint32: the classic truncation bug this guards against.
    EXPECT_EQ(first_fault(R"({"objects": [{"mesh": {"sphere": {"slices": 4294967808}}}]})").code,
              protocol::error_code::too_large);
}

TEST(ParseScene, OutputQualityIsAnIntegerFrom1To100) {
    const auto quality = [](const std::string& v) {
        return parse_valid(with_objects(R"("output": {"quality": )" + v + "}")).output.quality;
    };
    EXPECT_FALSE(parse_valid(with_objects("")).output.quality);
    EXPECT_EQ(quality("1"), 1U);
    EXPECT_EQ(quality("100"), 100U);
    EXPECT_EQ(quality("75.0"), 75U);
    for (const auto& [v, code] : {std::pair{"0", protocol::error_code::invalid_value},
                                  std::pair{"101", protocol::error_code::invalid_value},
                                  std::pair{"-5", protocol::error_code::invalid_value},
                                  std::pair{"90.5", protocol::error_code::wrong_type},
                                  std::pair{"\"high\"", protocol::error_code::wrong_type}}) {
        const auto f =
            first_fault(with_objects(std::string(R"("output": {"quality": )") + v + "}"));
        EXPECT_EQ(f.code, code) << v;
        EXPECT_EQ(f.pointer, "/output/quality") << v;
    }
}

TEST(ParseScene, NonFiniteNumbersAreInvalidValuesAtTheirPlace) {
    EXPECT_FAULT(R"({"objects": [{"mesh": {"sphere": {"radius": 1e400}}}]})", "invalid_value",
                 "/objects/0/mesh/sphere/radius");
    EXPECT_FAULT(R"({"ambient": [1, -1e999, 0], "objects": []})", "invalid_value", "/ambient/1");
}

TEST(ParseScene, DuplicateKeysAreRejectedAtTheSecondOccurrence) {
    EXPECT_FAULT(R"({"objects": [], "image": {"width": 5, "width": 6}})", "invalid_json",
                 "/image/width");
    EXPECT_FAULT(R"({"objects": [], "objects": []})", "invalid_json", "/objects");
}

TEST(ParseScene, SyntaxErrorsCarryLineAndColumn) {
    const auto f = first_fault("{\"objects\": [\n  {\"mesh\": {\"sphere\": {}}},\n  ]\n}");
    EXPECT_EQ(f.code, protocol::error_code::invalid_json);
    EXPECT_NE(f.detail.find("line 3, column 3"), std::string::npos) << f.detail;
    EXPECT_EQ(f.pointer, "/objects");
    EXPECT_EQ(first_fault("").code, protocol::error_code::invalid_json);
    EXPECT_EQ(first_fault("{} trailing").code, protocol::error_code::invalid_json);
}

TEST(ParseScene, InvalidUtf8IsInvalidJsonWithAPrintableDetail) {
    const auto f = first_fault("{\"objects\": [], \"x\xff\": 1}");
    EXPECT_EQ(f.code, protocol::error_code::invalid_json);
    // The detail must itself be valid UTF-8, or the problem document could not be written.
    const protocol::fault faults[] = {f};
    EXPECT_NO_THROW(static_cast<void>(protocol::problem_document(faults).dump()));
}

TEST(ParseScene, NestingIsLimitedBeforeTheContainerIsFilled) {
    std::string deep(100000, '[');
    const auto f = first_fault(deep);
    EXPECT_EQ(f.code, protocol::error_code::too_large);
    EXPECT_EQ(f.pointer->size(), 2u * 32u) << "the 33rd container is the first too deep";
    protocol::limits shallow;
    shallow.max_json_depth = 3;
    EXPECT_EQ(first_fault(R"({"objects": [{"mesh": {"sphere": {}}}]})", shallow).pointer,
              "/objects/0/mesh");
}

TEST(ParseScene, TopLevelMustBeAnObject) {
    EXPECT_FAULT("[]", "wrong_type", "");
    EXPECT_FAULT("42", "wrong_type", "");
    EXPECT_FAULT("{}", "missing_field", "/objects");
}

TEST(ParseScene, NamedMaterialsAreResolvedIntoObjects) {
    const auto s = parse_valid(R"({
        "materials": {"red": {"diffuse": [1, 0, 0]}, "a/b~c": {"shininess": 7}},
        "objects": [{"mesh": {"box": {}}, "material": "red"},
                    {"mesh": {"box": {}}, "material": "a/b~c"},
                    {"mesh": {"box": {}}, "material": {"emission": [0, 1, 0, 0.5]}}]})");
    EXPECT_EQ(s.objects[0].surface.diffuse, protocol::rgba(1, 0, 0, 1));
    EXPECT_EQ(s.objects[1].surface.shininess, 7);
    // Only the diffuse alpha is read by the lighting equation; others are normalized to 1.
    EXPECT_EQ(s.objects[2].surface.emission, protocol::rgba(0, 1, 0, 1));
    // Names with '/' and '~' are escaped in pointers (RFC 6901).
    EXPECT_FAULT(R"({"materials": {"a/b~c": {"shininess": -1}}, "objects": []})", "invalid_value",
                 "/materials/a~1b~0c/shininess");
    EXPECT_FAULT(R"({"objects": [{"mesh": {"box": {}}, "material": "gold"}]})", "invalid_value",
                 "/objects/0/material");
}

TEST(ParseScene, LightsKeepOnlyWhatCanChangeTheImage) {
    const auto s = parse_valid(with_objects(R"("lights": [
        {"position": [0, 1, 0, 0], "attenuation": [0, 0, 1]},
        {"position": [1, 2, 3, 1], "spot": {"direction": [0, -1, 0], "cutoff": 180, "exponent": 9}},
        {"position": [1, 2, 3, 1], "spot": {"direction": [0, -1, 0], "cutoff": 30}, "frame": "eye"}
    ])"));
    ASSERT_EQ(s.lights.size(), 3u);
    EXPECT_TRUE(s.lights[0].is_directional());
    EXPECT_EQ(s.lights[0].attenuation, glm::dvec3(1, 0, 0)) << "ignored for directional lights";
    EXPECT_FALSE(s.lights[1].spot.has_value()) << "cutoff 180 is no cone";
    ASSERT_TRUE(s.lights[2].spot.has_value());
    EXPECT_EQ(s.lights[2].spot->cutoff, 30);
    EXPECT_EQ(s.lights[2].spot->exponent, 0);
    EXPECT_EQ(s.lights[2].frame, protocol::light_frame::eye);
}

TEST(ParseScene, TransformStepsAreComposedInOrder) {
    const auto s = parse_valid(R"({"objects": [{"mesh": {"box": {}}, "transform": [
        {"translate": [1, 0, 0]}, {"rotate": {"angle": 90, "axis": [0, 0, 1]}},
        {"scale": [2, 1, 1]}]}]})");
    const glm::dvec4 p = s.objects[0].model * glm::dvec4(1, 0, 0, 1);
    EXPECT_EQ(p, glm::dvec4(1, 2, 0, 1));
    const auto m = parse_valid(R"({"objects": [{"mesh": {"box": {}}, "transform": {"matrix":
        [1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  5, 6, 7, 1]}}]})");
    EXPECT_EQ(m.objects[0].model[3], glm::dvec4(5, 6, 7, 1)) << "column-major";
}

TEST(ParseScene, ExplicitMeshesAreCheckedAndKept) {
    const auto s = parse_valid(R"({"objects": [{"mesh": {
        "positions": [0, 0, 0,  1, 0, 0,  1, 1, 0,  0, 1, 0],
        "faces": [[0, 1, 2, 3], [0, 2, 3]],
        "normals": [0, 0, 1,  0, 0, 1,  0, 0, 1,  0, 0, 2]}}]})");
    const auto& m = std::get<protocol::explicit_mesh>(s.objects[0].shape);
    EXPECT_EQ(m.vertex_count(), 4u);
    EXPECT_EQ(m.face_sizes, (std::vector<std::uint32_t>{4, 3}));
    EXPECT_EQ(m.indices, (std::vector<std::uint32_t>{0, 1, 2, 3, 0, 2, 3}));
    ASSERT_TRUE(m.normals.has_value());
    const auto size = protocol::drawn_size(s.objects[0].shape);
    EXPECT_EQ(size->triangles, 3u);
    EXPECT_EQ(size->vertices, 4u);

    EXPECT_FAULT(R"({"objects": [{"mesh": {"positions": [0, 0, 0], "triangles": [0, 0, 1]}}]})",
                 "index_out_of_range", "/objects/0/mesh/triangles/2");
    EXPECT_FAULT(R"({"objects": [{"mesh": {"positions": [0, 0, 0], "triangles": [0, 0, -1]}}]})",
                 "index_out_of_range", "/objects/0/mesh/triangles/2");
    EXPECT_FAULT(R"({"objects": [{"mesh": {"positions": [0,0,0, 1,0,0, 0,1,0],
                 "triangles": [0, 1, 2], "normals": [0,0,1, 0,0,0, 0,0,1]}}]})",
                 "invalid_value", "/objects/0/mesh/normals/3");
}

TEST(ParseScene, FlatModeCountsEveryFaceCornerAsAVertex) {
    const auto s = parse_valid(R"({"objects": [{"mesh": {
        "positions": [0, 0, 0,  1, 0, 0,  1, 1, 0,  0, 1, 0],
        "triangles": [0, 1, 2,  0, 2, 3], "normals_mode": "flat"}}]})");
    EXPECT_EQ(protocol::drawn_size(s.objects[0].shape)->vertices, 6u);
}

TEST(ParseScene, CameraRules) {
    EXPECT_FAULT(with_objects(R"("camera": {"eye": [1, 2, 3], "at": [1, 2, 3]})"),
                 "degenerate_camera", "/camera");
    EXPECT_FAULT(with_objects(R"("camera": {"eye": [0, 5, 0], "up": [0, -2, 0]})"),
                 "degenerate_camera", "/camera");
    EXPECT_FAULT(with_objects(R"("camera": {"up": [0, 0, 0]})"), "degenerate_camera", "/camera");
    // A camera 1e7 away with a 1-unit view vector is fine: the check is relative, not absolute.
    parse_valid(with_objects(R"("camera": {"eye": [1e7, 0, 3], "at": [1e7, 0, 2]})"));
    EXPECT_FAULT(with_objects(R"("camera": {"near": 10, "far": 10})"), "invalid_value",
                 "/camera/far");
    EXPECT_FAULT(with_objects(R"("camera": {"fovy": 180})"), "invalid_value", "/camera/fovy");
    EXPECT_FAULT(with_objects(R"("camera": {"projection": "orthographic", "fovy": 30})"),
                 "invalid_value", "/camera/fovy");
    EXPECT_FAULT(with_objects(R"("camera": {"left": -1})"), "invalid_value", "/camera/left");
    EXPECT_FAULT(with_objects(R"("camera": {"projection": "orthographic", "left": 3})"),
                 "invalid_value", "/camera/right");
}

TEST(ParseScene, FollowOnFaultsAreNotReported) {
    // near is wrong; "far > near" must not also fire against near's default.
    const auto result =
        protocol::parse_scene(with_objects(R"("camera": {"near": -1, "far": 0.05})"));
    ASSERT_EQ(result.faults.size(), 1u);
    EXPECT_EQ(result.faults[0].pointer, "/camera/near");
}

TEST(ParseScene, IndependentFaultsAreAllReportedUpToTheCap) {
    const auto result = protocol::parse_scene(
        R"({"image": {"widht": 1}, "shading": "gouraud", "objects": [{"mesh": {"sphere": {"radius": 0}}}]})");
    ASSERT_EQ(result.faults.size(), 3u);
    std::string many = R"({"objects": [)";
    for (int i = 0; i < 100; ++i) {
        many += std::string(i ? "," : "") + R"({"mesh": {"sphere": {"radius": -1}}})";
    }
    EXPECT_EQ(protocol::parse_scene(many + "]}").faults.size(), protocol::max_reported_faults);
}

TEST(ParseScene, LimitsAreConfigurable) {
    protocol::limits small;
    small.max_width = 100;
    small.max_lights = 1;
    small.max_tessellation = 64;
    EXPECT_EQ(first_fault(with_objects(R"("image": {"width": 101})"), small).code,
              protocol::error_code::too_large);
    const auto f =
        first_fault(R"({"objects": [{"mesh": {"sphere": {"slices": 9, "stacks": 8}}}]})", small);
    EXPECT_EQ(f.code, protocol::error_code::too_large);
    EXPECT_EQ(f.pointer, "/objects/0/mesh/sphere");
    EXPECT_NE(f.detail.find("max_tessellation"), std::string::npos) << "the limit is named";
    EXPECT_NE(f.detail.find("64"), std::string::npos) << "and its value given";
    EXPECT_EQ(
        first_fault(with_objects(R"("lights": [{"position": [0,0,1,0]}, {"position": [0,0,1,0]}])"),
                    small)
            .pointer,
        "/lights");
    small.max_body_bytes = 10;
    const auto body = first_fault(R"({"objects": []})", small);
    EXPECT_EQ(body.code, protocol::error_code::too_large);
    EXPECT_FALSE(body.pointer.has_value());
}

TEST(ParseScene, SceneTotalsUseCheckedArithmetic) {
    protocol::limits bounds;
    bounds.max_triangles = 1000;
    // A 32 x 16 sphere draws 2 * 32 * 15 = 960 triangles: one fits in 1000, two do not.
    const auto f =
        first_fault(R"({"objects": [{"mesh": {"sphere": {}}}, {"mesh": {"sphere": {}}}]})", bounds);
    EXPECT_EQ(f.code, protocol::error_code::too_large);
    EXPECT_EQ(f.pointer, "/objects");
    EXPECT_NE(f.detail.find("1920 triangles"), std::string::npos) << f.detail;
}

TEST(ParseScene, PixelAndSampleBudgets) {
    EXPECT_FAULT(with_objects(R"("image": {"width": 8192, "height": 8192})"), "too_large",
                 "/image");
    EXPECT_FAULT(with_objects(R"("image": {"width": 4096, "height": 4096, "samples": 4})"),
                 "too_large", "/image");
    EXPECT_FAULT(with_objects(R"("image": {"samples": 3})"), "invalid_value", "/image/samples");
    parse_valid(with_objects(R"("image": {"width": 4096, "height": 4096, "samples": 2})"));
}

} // namespace
