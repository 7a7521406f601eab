// A sphere's or a torus's slices and stacks: a fixed count or "auto", never one mistaken for
// the other, and the worst case of "auto" that every limit is checked against.

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/mesh_size.hpp>
#include <halfway/protocol/parse.hpp>

#include <gtest/gtest.h>

#include <string>

namespace halfway::protocol {
namespace {

scene parse_valid(const std::string& text, const limits& bounds = {}) {
    auto result = parse_scene(text, bounds);
    EXPECT_TRUE(result.value) << (result.value ? "" : problem_document(result.faults).dump());
    return result.value ? *result.value : scene{};
}

std::string with_mesh(const std::string& mesh) {
    return R"({"objects": [{"mesh": )" + mesh + "}]}";
}

template <typename Primitive>
const Primitive& first_shape(const scene& s) {
    return std::get<Primitive>(s.objects.at(0).shape);
}

TEST(TessellationCount, AFixedCountIsNeverAuto) {
    const tessellation_count fixed = 1024u;
    EXPECT_FALSE(fixed.is_automatic());
    EXPECT_EQ(fixed.fixed(), 1024u);
    EXPECT_EQ(fixed.automatic(), nullptr);

    const tessellation_count automatic = automatic_tessellation{};
    EXPECT_TRUE(automatic.is_automatic());
    EXPECT_EQ(automatic.fixed(), std::nullopt);
    ASSERT_NE(automatic.automatic(), nullptr);
    EXPECT_EQ(automatic.automatic()->max_error, 1);

    // Not even the count auto would at most choose equals auto.
    EXPECT_NE(fixed, automatic);
    automatic_tessellation tighter;
    tighter.max_error = 0.5;
    EXPECT_NE(tessellation_count(tighter), automatic);
}

TEST(TessellationCount, TheParserKeepsFixedCountsAndAutoApart) {
    const auto fixed = parse_valid(with_mesh(R"({"sphere": {"slices": 1024, "stacks": 512}})"));
    const auto& sphere = first_shape<protocol::sphere>(fixed);
    EXPECT_EQ(sphere.slices.fixed(), 1024u);
    EXPECT_EQ(sphere.stacks.fixed(), 512u);
    EXPECT_EQ(automatic_of(sphere), nullptr);
    EXPECT_EQ(canonical_json(fixed)["objects"][0]["mesh"]["sphere"]["slices"], 1024);

    limits bounds;
    bounds.max_tessellation = 5000;
    const auto half = parse_valid(
        with_mesh(R"({"torus": {"slices": 40, "stacks": "auto", "max_error": 2}})"), bounds);
    const auto& torus = first_shape<protocol::torus>(half);
    EXPECT_EQ(torus.slices.fixed(), 40u);
    ASSERT_TRUE(torus.stacks.is_automatic());
    EXPECT_EQ(torus.stacks.automatic()->max_error, 2);
    EXPECT_EQ(torus.stacks.automatic()->max_tessellation, 5000u) << "the limit it was parsed under";
    EXPECT_EQ(automatic_of(torus), torus.stacks.automatic());
    const auto canonical = canonical_json(half)["objects"][0]["mesh"]["torus"];
    EXPECT_EQ(canonical["slices"], 40);
    EXPECT_EQ(canonical["stacks"], "auto");
    EXPECT_EQ(canonical["max_error"], 2.0);
    EXPECT_FALSE(canonical.contains("max_tessellation")) << "the limits are not the scene's";
}

// "auto" counts as 1024 x 512, halved (slices first) while past max_tessellation; a fixed
// count beside it stays and is halved around.
TEST(TessellationCount, TheWorstCaseOfAuto) {
    const auto both = parse_valid(with_mesh(R"({"sphere": {"slices": "auto", "stacks": "auto"}})"));
    EXPECT_EQ(most_auto_may_choose(first_shape<sphere>(both)),
              (grid_size{auto_slices_bound, auto_stacks_bound}));
    EXPECT_EQ(auto_slices_bound, 1024u);
    EXPECT_EQ(auto_stacks_bound, 512u);

    limits small;
    small.max_tessellation = 10000;
    const auto halved =
        parse_valid(with_mesh(R"({"sphere": {"slices": "auto", "stacks": "auto"}})"), small);
    EXPECT_EQ(most_auto_may_choose(first_shape<sphere>(halved)), (grid_size{128, 64}));

    const auto beside = parse_valid(with_mesh(R"({"torus": {"slices": "auto", "stacks": 2000}})"));
    EXPECT_EQ(most_auto_may_choose(first_shape<torus>(beside)), (grid_size{512, 2000}));

    const auto fixed = parse_valid(with_mesh(R"({"torus": {"slices": 7, "stacks": 9}})"));
    EXPECT_EQ(most_auto_may_choose(first_shape<torus>(fixed)), (grid_size{7, 9}));
}

// The limits see the worst case: a 1024 x 512 sphere draws 1025 x 513 vertices and
// 2 x 1024 x 511 triangles, so "auto" fits max_vertices of exactly that and not one less.
TEST(TessellationCount, LimitsAreCheckedAgainstTheWorstCase) {
    const std::string text = with_mesh(R"({"sphere": {"slices": "auto", "stacks": "auto"}})");
    const auto size = drawn_size(first_shape<sphere>(parse_valid(text)));
    ASSERT_TRUE(size);
    EXPECT_EQ(size->vertices, 1025u * 513u);
    EXPECT_EQ(size->triangles, 2u * 1024u * 511u);
    EXPECT_EQ(tessellation(first_shape<sphere>(parse_valid(text))), 1024u * 512u);

    limits exact;
    exact.max_vertices = 1025u * 513u;
    EXPECT_TRUE(parse_scene(text, exact).value);
    limits one_less = exact;
    one_less.max_vertices -= 1;
    const auto rejected = parse_scene(text, one_less);
    ASSERT_FALSE(rejected.value);
    ASSERT_EQ(rejected.faults.size(), 1u);
    EXPECT_EQ(rejected.faults[0].code, error_code::too_large);
    EXPECT_NE(rejected.faults[0].detail.find("525825 vertices"), std::string::npos)
        << rejected.faults[0].detail;

    // Halving cannot take an auto count below its minimum: next to a fixed million stacks,
    // slices stops at 4 (4 / 2 is under 3), and max_tessellation rejects 4 x 1000000.
    const auto too_many =
        parse_scene(with_mesh(R"({"sphere": {"slices": "auto", "stacks": 1000000}})"));
    ASSERT_FALSE(too_many.value);
    ASSERT_EQ(too_many.faults.size(), 1u);
    EXPECT_EQ(too_many.faults[0].pointer, "/objects/0/mesh/sphere");
    EXPECT_NE(too_many.faults[0].detail.find("slices x stacks is 4000000"), std::string::npos)
        << too_many.faults[0].detail;
}

} // namespace
} // namespace halfway::protocol

namespace halfway::protocol {
namespace {

// A teapot's subdivisions: fixed or "auto" with its budget, the canonical form keeping "auto",
// and the worst case of "auto" (128, halved while 32 n^2 is past max_tessellation) that the
// limits are checked against, so a scene of many "auto" teapots is refused up front.
TEST(TessellationCount, TheTeapotsSubdivisions) {
    const auto fixed = parse_valid(with_mesh(R"({"teapot": {"size": 3, "subdivisions": 5}})"));
    const auto& five = first_shape<teapot>(fixed);
    EXPECT_EQ(five.size, 3);
    EXPECT_EQ(five.subdivisions.fixed(), 5u);
    EXPECT_EQ(automatic_of(five), nullptr);
    EXPECT_EQ(drawn_size(five)->vertices, 32u * 36);
    EXPECT_EQ(drawn_size(five)->triangles, 64u * 25 - 40);
    EXPECT_EQ(canonical_json(fixed)["objects"][0]["mesh"]["teapot"]["subdivisions"], 5);
    EXPECT_EQ(first_shape<teapot>(parse_valid(with_mesh(R"({"teapot": {}})"))).subdivisions.fixed(),
              8u);

    limits bounds;
    bounds.max_tessellation = 40000;
    const auto automatic =
        parse_valid(with_mesh(R"({"teapot": {"subdivisions": "auto", "max_error": 0.5}})"), bounds);
    const auto& pot = first_shape<teapot>(automatic);
    ASSERT_NE(automatic_of(pot), nullptr);
    EXPECT_EQ(automatic_of(pot)->max_error, 0.5);
    EXPECT_EQ(automatic_of(pot)->max_tessellation, 40000u);
    // 128 -> 64 -> 32: 32 x 32^2 = 32768 fits 40000.
    EXPECT_EQ(most_auto_may_choose(pot), 32u);
    EXPECT_EQ(tessellation(pot), 32u * 32 * 32);
    const auto canonical = canonical_json(automatic)["objects"][0]["mesh"]["teapot"];
    EXPECT_EQ(canonical["subdivisions"], "auto");
    EXPECT_EQ(canonical["max_error"], 0.5);
    EXPECT_EQ(most_auto_may_choose(first_shape<teapot>(
                  parse_valid(with_mesh(R"({"teapot": {"subdivisions": "auto"}})")))),
              auto_subdivisions_bound);

    // Fixed past max_tessellation: too_large at the teapot, saying which product.
    const auto big = parse_scene(with_mesh(R"({"teapot": {"subdivisions": 36}})"), bounds);
    ASSERT_FALSE(big.value);
    EXPECT_EQ(big.faults.at(0).code, error_code::too_large);
    EXPECT_NE(big.faults.at(0).detail.find("32 x subdivisions^2 is 41472"), std::string::npos)
        << big.faults.at(0).detail;
}

} // namespace
} // namespace halfway::protocol
