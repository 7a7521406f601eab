// The "did you mean" of an unknown_field: the edit distance, the bound that keeps suggestions
// to typos, and the parser's details for unknown keys.

#include <halfway/protocol/nearest_name.hpp>
#include <halfway/protocol/parse.hpp>

#include <gtest/gtest.h>

#include <array>
#include <string>
#include <string_view>

namespace {

namespace protocol = halfway::protocol;
using namespace std::string_view_literals;

TEST(EditDistance, CountsInsertionsDeletionsSubstitutionsAndAdjacentSwaps) {
    EXPECT_EQ(protocol::edit_distance("lights", "lights"), 0u);
    EXPECT_EQ(protocol::edit_distance("light", "lights"), 1u);   // insertion
    EXPECT_EQ(protocol::edit_distance("lightss", "lights"), 1u); // deletion
    EXPECT_EQ(protocol::edit_distance("lichts", "lights"), 1u);  // substitution
    EXPECT_EQ(protocol::edit_distance("lihgts", "lights"), 1u);  // adjacent swap: one edit
    EXPECT_EQ(protocol::edit_distance("Lights", "lights"), 0u) << "ASCII case is free";
    EXPECT_EQ(protocol::edit_distance("", "eye"), 3u);
    EXPECT_EQ(protocol::edit_distance("camera", ""), 6u);
    EXPECT_EQ(protocol::edit_distance("kitten", "sitting"), 3u);
    EXPECT_EQ(protocol::edit_distance("ca", "abc"), 3u) << "optimal string alignment, not full "
                                                           "Damerau-Levenshtein (which says 2)";
}

TEST(EditDistance, BoundGrowsWithTheName) {
    EXPECT_EQ(protocol::suggestion_distance_bound(1), 1u);
    EXPECT_EQ(protocol::suggestion_distance_bound(4), 1u);
    EXPECT_EQ(protocol::suggestion_distance_bound(5), 2u);
    EXPECT_EQ(protocol::suggestion_distance_bound(8), 2u);
    EXPECT_EQ(protocol::suggestion_distance_bound(9), 3u);
    EXPECT_EQ(protocol::suggestion_distance_bound(40), 3u);
}

constexpr std::array root_fields{"image"sv,  "camera"sv,    "shading"sv, "model"sv, "ambient"sv,
                                 "lights"sv, "materials"sv, "objects"sv, "output"sv};

TEST(NearestName, SuggestsTyposOfAKnownName) {
    EXPECT_EQ(protocol::nearest_name("lihgts", root_fields), "lights");
    EXPECT_EQ(protocol::nearest_name("light", root_fields), "lights");
    EXPECT_EQ(protocol::nearest_name("Camera", root_fields), "camera");
    EXPECT_EQ(protocol::nearest_name("materail", root_fields), "materials");
    EXPECT_EQ(protocol::nearest_name("objcts", root_fields), "objects");
}

TEST(NearestName, NeverSuggestsAWildlyDifferentName) {
    EXPECT_FALSE(protocol::nearest_name("colour", root_fields));
    EXPECT_FALSE(protocol::nearest_name("x", root_fields));
    EXPECT_FALSE(protocol::nearest_name("background", root_fields)) << "an image field, elsewhere";
    EXPECT_FALSE(protocol::nearest_name("", root_fields));
    constexpr std::array meshes{"sphere"sv, "box"sv, "cone"sv};
    EXPECT_FALSE(protocol::nearest_name("cube", meshes)) << "2 from cone: past the bound of 4 "
                                                            "letters";
    EXPECT_FALSE(protocol::nearest_name("anything", std::span<const std::string_view>()));
}

TEST(NearestName, ATieSuggestsNothing) {
    constexpr std::array names{"near"sv, "fear"sv};
    EXPECT_FALSE(protocol::nearest_name("bear", names));
    EXPECT_EQ(protocol::nearest_name("nearr", names), "near");
}

std::string first_detail(std::string_view scene) {
    const auto parsed = protocol::parse_scene(scene);
    return parsed.faults.empty() ? std::string("(accepted)") : parsed.faults.front().detail;
}

TEST(UnknownField, DetailSuggestsTheNearestFieldOfThatObject) {
    const auto root = protocol::parse_scene(R"({"objects": [], "lihgts": []})");
    ASSERT_EQ(root.faults.size(), 1u);
    EXPECT_EQ(root.faults[0].code, protocol::error_code::unknown_field);
    EXPECT_EQ(root.faults[0].pointer, "/lihgts");
    EXPECT_NE(root.faults[0].detail.find("did you mean \"lights\"?"), std::string::npos)
        << root.faults[0].detail;
    // The fields of the object the key is in, not of the scene: "widht" is near image.width.
    EXPECT_NE(first_detail(R"({"objects": [], "image": {"widht": 8}})").find("\"width\"?"),
              std::string::npos);
    EXPECT_NE(
        first_detail(R"({"objects": [{"mesh": {"spehre": {}}}]})").find("did you mean \"sphere\"?"),
        std::string::npos);
    EXPECT_NE(first_detail(R"({"objects": [{"mesh": {"sphere": {"raduis": 1}}}]})")
                  .find("did you mean \"radius\"?"),
              std::string::npos);
}

TEST(UnknownField, NoSuggestionWhenNothingIsNear) {
    const auto detail = first_detail(R"({"objects": [], "colour": [1, 0, 0, 1]})");
    EXPECT_NE(detail.find("unknown field \"colour\""), std::string::npos) << detail;
    EXPECT_EQ(detail.find("did you mean"), std::string::npos) << detail;
}

} // namespace
