// The content hash: equal where only the spelling differs, different wherever the image can.

#include "test_scenes.hpp"

#include <halfway/protocol/canonical.hpp>

#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

namespace {

namespace protocol = halfway::protocol;
using halfway::test::parse_valid;

std::string hash_of(std::string_view text) {
    return protocol::content_hash(parse_valid(text));
}

TEST(CanonicalHash, IsSha256OfTheCanonicalText) {
    const auto s = parse_valid(protocol::default_scene_json());
    const std::string h = protocol::content_hash(s);
    EXPECT_EQ(h.rfind("sha256:", 0), 0u);
    EXPECT_EQ(h.size(), 7u + 64u);
}

// output.quality changes only a lossy format's bytes, so the hash leaves it out and the ETag
// adds the quality a JPEG or WebP is encoded with (server::make_etag): a PNG keeps one cache
// entry whatever quality the scene names.
TEST(CanonicalHash, LeavesOutputQualityToTheEtag) {
    EXPECT_EQ(hash_of(R"({"objects": [], "output": {"quality": 30}})"),
              hash_of(R"({"objects": []})"));
    EXPECT_NE(hash_of(R"({"objects": [], "output": {"compression": "small"}})"),
              hash_of(R"({"objects": []})"));
    // The canonical form, a scene itself, keeps it.
    const auto canonical =
        protocol::canonical_json(parse_valid(R"({"objects": [], "output": {"quality": 30}})"));
    EXPECT_EQ(canonical["output"]["quality"], 30);
}

TEST(CanonicalHash, IgnoresKeyOrderWhitespaceAndNumberSpelling) {
    const std::string a = R"({"objects": [{"mesh": {"sphere": {"radius": 1, "slices": 40}}}],
                              "image": {"width": 300, "height": 200}})";
    const std::string b =
        "{\n\t\"image\" : {\"height\":2e2,\"width\":300.0},\"objects\":[{\"mesh\":{\"sphere\":"
        "{\"slices\":4.0e1,\"radius\":1.000}}}]}";
    EXPECT_EQ(hash_of(a), hash_of(b));
    EXPECT_EQ(hash_of(R"({"objects": [], "ambient": [0.1, 0.2, 0.3]})"),
              hash_of(R"({"objects": [], "ambient": [1e-1, 0.2, 0.30, 1]})"));
    EXPECT_EQ(hash_of(R"({"objects": [], "ambient": [0, 0, 0]})"),
              hash_of(R"({"objects": [], "ambient": [-0.0, 0, 0]})"));
}

TEST(CanonicalHash, IgnoresExplicitlyWrittenDefaults) {
    const std::string minimal = R"({"objects": [{"mesh": {"sphere": {}}}]})";
    const std::string spelled_out = R"({
        "image": {"width": 512, "height": 512, "background": [0, 0, 0, 1], "samples": 1},
        "camera": {"eye": [0, 0, 3], "at": [0, 0, 0], "up": [0, 1, 0],
                   "projection": "perspective", "fovy": 45, "near": 0.1, "far": 100},
        "shading": "vertex", "model": "blinn-phong", "ambient": [0, 0, 0, 1], "lights": [],
        "materials": {},
        "objects": [{"mesh": {"sphere": {"radius": 1, "slices": 32, "stacks": 16}},
                     "material": {"ambient": [0.2, 0.2, 0.2, 1], "diffuse": [0.8, 0.8, 0.8, 1],
                                  "specular": [0, 0, 0, 1], "emission": [0, 0, 0, 1],
                                  "shininess": 0},
                     "transform": []}],
        "output": {"compression": "fast"}})";
    EXPECT_EQ(hash_of(minimal), hash_of(spelled_out));
}

TEST(CanonicalHash, IgnoresWhatTheLightingEquationNeverReads) {
    const std::string named = R"({"materials": {"m": {"diffuse": [1, 0, 0]}, "unused": {}},
        "objects": [{"mesh": {"box": {}}, "material": "m"}]})";
    const std::string inline_material =
        R"({"objects": [{"mesh": {"box": {}}, "material": {"diffuse": [1, 0, 0, 1]}}]})";
    EXPECT_EQ(hash_of(named), hash_of(inline_material));
    // A spot with cutoff 180 is no spot; attenuation of a directional light is never applied;
    // alphas other than the diffuse one are never read.
    EXPECT_EQ(hash_of(R"({"objects": [], "lights": [{"position": [1, 2, 3, 1],
                  "spot": {"direction": [1, 0, 0], "cutoff": 180, "exponent": 50}}]})"),
              hash_of(R"({"objects": [], "lights": [{"position": [1, 2, 3, 1]}]})"));
    EXPECT_EQ(hash_of(R"({"objects": [], "lights": [{"position": [0, 0, 1, 0],
                  "attenuation": [1, 2, 3], "ambient": [0.5, 0.5, 0.5, 0.25]}]})"),
              hash_of(R"({"objects": [], "lights": [{"position": [0, 0, 1, 0],
                  "ambient": [0.5, 0.5, 0.5]}]})"));
    // Steps that compose to the same matrix as a given matrix hash the same.
    EXPECT_EQ(
        hash_of(R"({"objects": [{"mesh": {"box": {}}, "transform": [{"translate": [1, 2, 3]}]}]})"),
        hash_of(R"({"objects": [{"mesh": {"box": {}}, "transform": {"matrix":
                  [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 2, 3, 1]}}]})"));
    EXPECT_EQ(hash_of(R"({"objects": [{"mesh": {"positions": [0,0,0, 1,0,0, 0,1,0],
                  "faces": [[0, 1, 2]]}}]})"),
              hash_of(R"({"objects": [{"mesh": {"positions": [0,0,0, 1,0,0, 0,1,0],
                  "triangles": [0, 1, 2]}}]})"));
}

TEST(CanonicalHash, CanonicalFormIsAValidSceneWithTheSameHash) {
    for (const std::string& text :
         {std::string(protocol::default_scene_json()),
          std::string(R"({"camera": {"projection": "orthographic"}, "image": {"width": 300},
            "lights": [{"position": [1, 2, 3, 1], "spot": {"direction": [0, -1, 0], "cutoff": 20}},
                       {"position": [0, 1, 0, 0], "frame": "eye"}],
            "objects": [{"mesh": {"positions": [0,0,0, 1,0,0, 1,1,0, 0,1,0],
                                  "faces": [[0, 1, 2, 3]], "normals_mode": "flat"}},
                        {"mesh": {"torus": {}}, "transform": [{"scale": [1, -1, 0]}]},
                        {"mesh": {"plane": {"divisions": [3, 4]}}},
                        {"mesh": {"cone": {"cap": false}}}, {"mesh": {"cylinder": {}}}]})")}) {
        const auto first = parse_valid(text);
        const std::string canonical = protocol::canonical_text(first);
        const auto second = parse_valid(canonical);
        EXPECT_EQ(protocol::canonical_text(second), canonical);
        EXPECT_EQ(protocol::content_hash(second), protocol::content_hash(first));
    }
}

TEST(CanonicalHash, EveryChangeThatCanChangeTheImageChangesTheHash) {
    // Each variant changes one thing that shows in the image (or in the output bytes); all
    // hashes must be pairwise distinct.
    const std::string base = R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}],
        "objects": [{"mesh": {"sphere": {}}}]})";
    const std::vector<std::string> variants{
        base,
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "image": {"width": 511}, "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "image": {"samples": 4}, "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "image": {"background": [0, 0, 0, 0.5]}, "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "camera": {"fovy": 46}, "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "camera": {"far": 99}, "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "camera": {"projection": "orthographic"}, "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "shading": "fragment", "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "model": "phong", "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "ambient": [0.1, 0, 0], "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1.0000001], "diffuse": [1, 0, 0]}], "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0], "frame": "eye"}], "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0], "attenuation": [1, 0.1, 0]}], "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0], "spot": {"direction": [-1, -2, -3], "cutoff": 90}}], "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0.001]}], "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}, {"position": [0, 0, 1, 0], "diffuse": [0, 0, 0], "specular": [0, 0, 0]}], "objects": [{"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "objects": [{"mesh": {"sphere": {"slices": 33}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "objects": [{"mesh": {"sphere": {"radius": 0.999}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "objects": [{"mesh": {"sphere": {}}, "material": {"diffuse": [0.8, 0.8, 0.8, 0.99]}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "objects": [{"mesh": {"sphere": {}}, "material": {"shininess": 1}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "objects": [{"mesh": {"sphere": {}}, "transform": [{"rotate": {"angle": 1, "axis": [0, 1, 0]}}]}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "objects": [{"mesh": {"sphere": {}}}, {"mesh": {"sphere": {}}}]})",
        R"({"lights": [{"position": [1, 2, 3, 1], "diffuse": [1, 0, 0]}], "objects": [{"mesh": {"sphere": {}}}], "output": {"compression": "small"}})",
    };
    std::set<std::string> hashes;
    for (const auto& v : variants) {
        EXPECT_TRUE(hashes.insert(hash_of(v)).second) << "hash collides for " << v;
    }
}

TEST(CanonicalHash, ObjectOrderIsPartOfTheScene) {
    // Opaque objects draw in scene order, so swapping two changes depth ties: a different hash.
    EXPECT_NE(hash_of(R"({"objects": [{"mesh": {"box": {}}}, {"mesh": {"sphere": {}}}]})"),
              hash_of(R"({"objects": [{"mesh": {"sphere": {}}}, {"mesh": {"box": {}}}]})"));
}

} // namespace
