// The parser must never crash, hang, throw or produce an unwritable problem document, whatever
// the bytes. A deterministic mutation fuzzer over the valid corpus and hand-made pathological
// inputs; the sanitizer build runs the same tests under ASan and UBSan.

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/parse.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
namespace protocol = halfway::protocol;

std::vector<std::string> seed_scenes() {
    std::vector<std::string> seeds{std::string(protocol::default_scene_json())};
    const fs::path dir = fs::path(HALFWAY_TEST_DATA_DIR) / "scenes" / "valid";
    if (fs::is_directory(dir)) {
        for (const auto& entry : fs::directory_iterator(dir)) {
            std::ifstream file(entry.path(), std::ios::binary);
            std::stringstream text;
            text << file.rdbuf();
            seeds.push_back(text.str());
        }
    }
    std::sort(seeds.begin(), seeds.end()); // directory order is not deterministic
    return seeds;
}

// Checks the one contract every outcome has: a value xor faults, and both writable.
void check_outcome(const std::string& input) {
    const auto result = protocol::parse_scene(input);
    ASSERT_NE(result.value.has_value(), !result.faults.empty());
    if (result.value) {
        const std::string canonical = protocol::canonical_text(*result.value);
        ASSERT_TRUE(protocol::parse_scene(canonical).value.has_value()) << canonical;
    } else {
        ASSERT_LE(result.faults.size(), protocol::max_reported_faults);
        for (const auto& f : result.faults) {
            if (f.pointer) {
                ASSERT_TRUE(f.pointer->empty() || f.pointer->front() == '/') << *f.pointer;
            }
        }
        static_cast<void>(protocol::problem_document(result.faults).dump());
    }
}

TEST(ParserRobustness, SurvivesRandomMutationsOfValidScenes) {
    const auto seeds = seed_scenes();
    std::mt19937_64 random(20261212);
    const std::string alphabet = "{}[]\",:0123456789.eE+-truefalsnl \n\\/\x01\xff\xc3";
    const std::vector<std::string> tokens{"1e400",  "-1",   "4294967808", "null",
                                          "[]",     "{}",   "\"x\"",      "0.5",
                                          "1e-400", "true", "[[[[",       "\"\\u0000\""};
    int parsed = 0;
    constexpr int iterations = 6000;
    for (int i = 0; i < iterations; ++i) {
        std::string text = seeds[random() % seeds.size()];
        const int edits = 1 + static_cast<int>(random() % 4);
        for (int e = 0; e < edits && !text.empty(); ++e) {
            const std::size_t at = random() % text.size();
            switch (random() % 5) {
            case 0: // flip a byte
                text[at] = alphabet[random() % alphabet.size()];
                break;
            case 1: // delete a run
                text.erase(at, 1 + random() % 8);
                break;
            case 2: // insert a token
                text.insert(at, tokens[random() % tokens.size()]);
                break;
            case 3: // truncate
                text.resize(at);
                break;
            default: // duplicate a slice (often produces duplicate keys)
                text.insert(at, text.substr(random() % text.size(), 1 + random() % 40));
                break;
            }
        }
        check_outcome(text);
        parsed += protocol::parse_scene(text).value.has_value();
    }
    // Some mutants stay valid (whitespace, digits): the fuzzer reaches the semantic checks,
    // not only the tokenizer.
    EXPECT_GT(parsed, 10);
    EXPECT_LT(parsed, iterations);
}

TEST(ParserRobustness, PathologicalInputsAreRejectedQuickly) {
    const auto start = std::chrono::steady_clock::now();
    std::vector<std::string> inputs{
        std::string(1'000'000, '['),
        std::string(1'000'000, '{'),
        "{\"objects\": [" + std::string(500'000, '1') + "]}",
        "{\"objects\": \"" + std::string(1'000'000, 'x') + "\"}",
    };
    // A million objects: rejected by count before any is read.
    std::string many = "{\"objects\": [";
    for (int i = 0; i < 1'000'000; ++i) {
        many += i ? ",{}" : "{}";
    }
    inputs.push_back(many + "]}");
    // A material map with 100k keys: duplicate detection must not be quadratic.
    std::string materials = "{\"objects\": [], \"materials\": {";
    for (int i = 0; i < 100'000; ++i) {
        materials += (i ? ",\"m" : "\"m") + std::to_string(i) + "\": {}";
    }
    inputs.push_back(materials + "}}");
    for (const auto& input : inputs) {
        check_outcome(input);
        EXPECT_FALSE(protocol::parse_scene(input).value.has_value());
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // Not a speed target: a guard against a quadratic path turning these into minutes.
    EXPECT_LT(seconds, 60.0);
}

TEST(ParserRobustness, HugeButValidMeshesParse) {
    // 100k triangles as an explicit mesh: far below every limit, must be accepted.
    std::string positions;
    std::string triangles;
    for (int i = 0; i < 100'000; ++i) {
        positions += (i ? "," : "") + std::to_string(i) + ",0," + std::to_string(i % 7);
    }
    for (int i = 0; i + 2 < 100'000; ++i) {
        triangles += (i ? "," : "") + std::to_string(i) + "," + std::to_string(i + 1) + "," +
                     std::to_string(i + 2);
    }
    const auto result =
        protocol::parse_scene("{\"objects\": [{\"mesh\": {\"positions\": [" + positions +
                              "], \"triangles\": [" + triangles + "]}}]}");
    ASSERT_TRUE(result.value.has_value()) << protocol::problem_document(result.faults).dump();
}

} // namespace
