// "auto" slices and stacks: what the parser keeps, and how the predictor's choice moves with
// the scene. Whether the choices meet their budget on real renders is measured against the
// ray-cast truth in tests/gl/accuracy_test.cpp and bench/speed_vs_error (docs/accuracy.md).

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/mesh_size.hpp>
#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/prediction/auto_tessellation.hpp>

#include <gtest/gtest.h>

#include <string>
#include <type_traits>
#include <utility>
#include <variant>

namespace halfway::renderer {
namespace {

protocol::scene parse(const std::string& text, const protocol::limits& bounds = {}) {
    auto result = protocol::parse_scene(text, bounds);
    EXPECT_TRUE(result.value) << (result.value ? ""
                                               : protocol::problem_document(result.faults).dump());
    return result.value ? *result.value : protocol::scene{};
}

std::string
scene_text(const std::string& shading, double shininess, int size,
           const std::string& mesh = R"({"sphere": {"slices": "auto", "stacks": "auto"}})",
           const std::string& model = "blinn-phong", const std::string& light = "[1, 2, 3, 1]") {
    return R"({"image": {"width": )" + std::to_string(size) + R"(, "height": )" +
           std::to_string(size) + R"(}, "shading": ")" + shading + R"(", "model": ")" + model +
           R"(", "lights": [{"position": )" + light + R"(}],
              "objects": [{"mesh": )" +
           mesh + R"(, "material": {"diffuse": [0.5, 0.4, 0.3],
                           "specular": [0.45, 0.45, 0.45], "shininess": )" +
           std::to_string(shininess) + "}}]}";
}

std::uint32_t chosen_slices(const std::string& text) {
    auto scene = parse(text);
    const auto choices = resolve_auto_tessellation(scene);
    EXPECT_EQ(choices.size(), 1u);
    return choices.empty() ? 0 : choices.front().slices;
}

TEST(AutoTessellation, TheParserKeepsAutoAndTheCapsForTheLimits) {
    const auto scene = parse(scene_text("vertex", 50, 512));
    const auto& sphere = std::get<protocol::sphere>(scene.objects[0].shape);
    EXPECT_TRUE(sphere.slices.is_automatic() && sphere.stacks.is_automatic());
    EXPECT_EQ(protocol::automatic_of(sphere)->max_error, 1);
    EXPECT_EQ(protocol::most_auto_may_choose(sphere).slices, 1024u);
    EXPECT_EQ(protocol::most_auto_may_choose(sphere).stacks, 512u);
    // The canonical form keeps "auto" (what it becomes is the renderer's, in the ETag's
    // version), so auto and its resolution hash differently.
    const auto canonical = protocol::canonical_json(scene);
    const auto& mesh = canonical["objects"][0]["mesh"]["sphere"];
    EXPECT_EQ(mesh["slices"], "auto");
    EXPECT_EQ(mesh["stacks"], "auto");
    EXPECT_EQ(mesh["max_error"], 1.0);
    const auto reparsed = parse(canonical.dump());
    EXPECT_EQ(protocol::content_hash(reparsed), protocol::content_hash(scene));
    EXPECT_NE(protocol::content_hash(parse(
                  scene_text("vertex", 50, 512, R"({"sphere": {"slices": 64, "stacks": 32}})"))),
              protocol::content_hash(scene));
    // A smaller max_tessellation halves the caps until they fit.
    protocol::limits small;
    small.max_tessellation = 10000;
    const auto capped = parse(scene_text("vertex", 50, 512), small);
    const auto capped_sphere =
        protocol::most_auto_may_choose(std::get<protocol::sphere>(capped.objects[0].shape));
    EXPECT_LE(std::uint64_t{capped_sphere.slices} * capped_sphere.stacks, 10000u);
    EXPECT_GE(capped_sphere.slices, 64u);
}

TEST(AutoTessellation, ResolvingReplacesAutoAndSaysWhat) {
    auto scene = parse(scene_text("fragment", 50, 512));
    const auto choices = resolve_auto_tessellation(scene);
    ASSERT_EQ(choices.size(), 1u);
    const auto& sphere = std::get<protocol::sphere>(scene.objects[0].shape);
    EXPECT_FALSE(sphere.slices.is_automatic() || sphere.stacks.is_automatic());
    EXPECT_EQ(sphere.slices, choices[0].slices);
    EXPECT_EQ(sphere.stacks, choices[0].stacks);
    EXPECT_EQ(choices[0].stacks, (choices[0].slices + 1) / 2) << "the reference grid's 2 : 1";
    EXPECT_TRUE(choices[0].meets_budget);
    EXPECT_LE(choices[0].predicted_max_error, 1.0);
    EXPECT_GT(predict_max_error(scene, 0, choices[0].slices - 8, choices[0].stacks - 4), 1.0)
        << "the cheapest that meets the budget, not more";
    EXPECT_EQ(
        describe(choices), "objects/0=" + std::to_string(choices[0].slices) + "x" +
                               std::to_string(choices[0].stacks) + ";predicted=" +
                               [&] {
                                   char text[32];
                                   std::snprintf(text, sizeof text, "%.3g",
                                                 choices[0].predicted_max_error);
                                   return std::string(text);
                               }() +
                               ";max_error=1");
    // Resolving again changes nothing: no auto is left.
    EXPECT_TRUE(resolve_auto_tessellation(scene).empty());
}

TEST(AutoTessellation, TheChoiceFollowsTheScene) {
    // Gouraud's error grows with shininess (a light beside the camera keeps the terminator,
    // where a small exponent's specular term steps, behind the silhouette); fragment shading's
    // does not.
    const std::string sphere = R"({"sphere": {"slices": "auto", "stacks": "auto"}})";
    const std::string beside = "[0.3, 0.4, 5, 1]";
    EXPECT_LT(chosen_slices(scene_text("vertex", 5, 512, sphere, "blinn-phong", beside)),
              chosen_slices(scene_text("vertex", 50, 512, sphere, "blinn-phong", beside)));
    // With the light at (1, 2, 3) the terminator is in sight, and the step of a small
    // exponent's specular term there needs cells of a pixel: more than a sharp highlight.
    EXPECT_GT(chosen_slices(scene_text("vertex", 2, 512)),
              chosen_slices(scene_text("vertex", 50, 512)));
    EXPECT_EQ(chosen_slices(scene_text("fragment", 5, 512)),
              chosen_slices(scene_text("fragment", 500, 512)));
    EXPECT_LT(chosen_slices(scene_text("fragment", 50, 512)),
              chosen_slices(scene_text("vertex", 50, 512)));
    // A larger image shows more of the limb, a tighter budget needs more.
    EXPECT_LT(chosen_slices(scene_text("fragment", 50, 256)),
              chosen_slices(scene_text("fragment", 50, 2048)));
    EXPECT_LT(chosen_slices(scene_text("fragment", 50, 512)),
              chosen_slices(scene_text(
                  "fragment", 50, 512,
                  R"({"sphere": {"slices": "auto", "stacks": "auto", "max_error": 0.25}})")));
    // Unlit, only the silhouette asks for slices: its chord within a quarter pixel, which
    // a smaller image allows with fewer.
    const std::string dark =
        R"({"objects": [{"mesh": {"sphere": {"slices": "auto", "stacks": "auto"}}}]})";
    const std::string small_dark =
        R"({"image": {"width": 64, "height": 64}, "objects": [{"mesh": {"sphere": {"slices": "auto", "stacks": "auto"}}}]})";
    EXPECT_LT(chosen_slices(small_dark), chosen_slices(dark));
    EXPECT_LE(chosen_slices(dark), chosen_slices(scene_text("fragment", 50, 512)));
}

TEST(AutoTessellation, ABudgetPastTheCapIsSaidSo) {
    auto scene = parse(scene_text(
        "vertex", 500, 512, R"({"sphere": {"slices": "auto", "stacks": "auto", "max_error": 0.1}})",
        "phong"));
    const auto choices = resolve_auto_tessellation(scene);
    ASSERT_EQ(choices.size(), 1u);
    EXPECT_FALSE(choices[0].meets_budget);
    EXPECT_EQ(choices[0].slices, 1024u);
    EXPECT_EQ(choices[0].stacks, 512u);
    EXPECT_NE(describe(choices).find(";capped"), std::string::npos);
}

TEST(AutoTessellation, OnlyTheAutoDimensionIsChosen) {
    auto scene =
        parse(scene_text("fragment", 50, 512, R"({"torus": {"slices": 96, "stacks": "auto"}})"));
    const auto choices = resolve_auto_tessellation(scene);
    ASSERT_EQ(choices.size(), 1u);
    const auto& torus = std::get<protocol::torus>(scene.objects[0].shape);
    EXPECT_EQ(torus.slices, 96u);
    EXPECT_EQ(choices[0].slices, 96u);
    EXPECT_GE(torus.stacks.fixed(), 3u);
}

// The renderer never chooses past the worst case the parser checked the limits against, with
// default limits, with a smaller max_tessellation, and beside a fixed count.
TEST(AutoTessellation, TheCapIsTheWorstCaseTheLimitsChecked) {
    const std::string tight =
        R"({"sphere": {"slices": "auto", "stacks": "auto", "max_error": 0.1}})";
    protocol::limits small;
    small.max_tessellation = 10000;
    for (const auto& [mesh, bounds] :
         {std::pair{tight, protocol::limits{}}, std::pair{tight, small},
          std::pair{
              std::string(R"({"torus": {"slices": "auto", "stacks": 2000, "max_error": 0.1}})"),
              protocol::limits{}}}) {
        SCOPED_TRACE(mesh + " under max_tessellation " + std::to_string(bounds.max_tessellation));
        const auto scene = parse(scene_text("vertex", 500, 512, mesh, "phong"), bounds);
        const auto choices = choose_tessellation(scene);
        ASSERT_EQ(choices.size(), 1u);
        EXPECT_FALSE(choices[0].meets_budget);
        const auto most = std::visit(
            [](const auto& shape) -> protocol::grid_size {
                using shape_type = std::decay_t<decltype(shape)>;
                if constexpr (std::is_same_v<shape_type, protocol::sphere> ||
                              std::is_same_v<shape_type, protocol::torus>) {
                    return protocol::most_auto_may_choose(shape);
                } else {
                    return {};
                }
            },
            scene.objects[0].shape);
        EXPECT_EQ(choices[0].slices, most.slices);
        EXPECT_EQ(choices[0].stacks, most.stacks);
        EXPECT_LE(std::uint64_t{choices[0].slices} * choices[0].stacks, bounds.max_tessellation);
    }
}

TEST(AutoTessellation, ChoosingLeavesTheSceneAsItIs) {
    auto scene = parse(scene_text("fragment", 50, 512));
    const auto chosen = choose_tessellation(scene);
    ASSERT_EQ(chosen.size(), 1u);
    EXPECT_TRUE(has_auto_tessellation(scene));
    const auto& sphere = std::get<protocol::sphere>(scene.objects[0].shape);
    EXPECT_TRUE(sphere.slices.is_automatic() && sphere.stacks.is_automatic());
    const auto resolved = resolve_auto_tessellation(scene);
    EXPECT_FALSE(has_auto_tessellation(scene));
    ASSERT_EQ(resolved.size(), 1u);
    EXPECT_EQ(describe(resolved), describe(chosen));
    EXPECT_EQ(sphere.slices.fixed(), chosen[0].slices);
    EXPECT_EQ(sphere.stacks.fixed(), chosen[0].stacks);
}

} // namespace
} // namespace halfway::renderer
