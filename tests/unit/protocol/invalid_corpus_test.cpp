// Every scene under tests/data/scenes: the valid ones parse, and each invalid one fails with
// exactly the code and JSON Pointer its manifest entry names (docs/scene.md is the rule book).

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/parse.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
namespace protocol = halfway::protocol;

const fs::path corpus_dir = fs::path(HALFWAY_TEST_DATA_DIR) / "scenes";

std::string read_file(const fs::path& path) {
    std::ifstream file(path, std::ios::binary);
    std::stringstream text;
    text << file.rdbuf();
    return text.str();
}

struct invalid_case {
    std::string file;
    std::string code;
    std::string pointer;
    std::string description;
};

// gtest prints parameters on failure; the file name says which case it was.
void PrintTo(const invalid_case& c, std::ostream* out) {
    *out << c.file;
}

std::vector<invalid_case> load_invalid_cases() {
    std::vector<invalid_case> cases;
    const auto manifest = nlohmann::json::parse(read_file(corpus_dir / "invalid" / "manifest.json"),
                                                nullptr, /*allow_exceptions=*/false);
    if (!manifest.is_object()) {
        return cases;
    }
    for (const auto& [file, entry] : manifest.items()) {
        cases.push_back({file, entry.value("code", ""), entry.value("pointer", "(none)"),
                         entry.value("description", "")});
    }
    return cases;
}

std::vector<std::string> list_json(const fs::path& dir) {
    std::vector<std::string> files;
    if (fs::is_directory(dir)) {
        for (const auto& entry : fs::directory_iterator(dir)) {
            if (entry.path().extension() == ".json" && entry.path().filename() != "manifest.json") {
                files.push_back(entry.path().filename().string());
            }
        }
    }
    std::sort(files.begin(), files.end());
    return files;
}

std::string test_name(const std::string& file) {
    std::string name = file.substr(0, file.rfind('.'));
    std::replace_if(
        name.begin(), name.end(), [](char c) { return !std::isalnum(c); }, '_');
    return name;
}

class InvalidScene : public ::testing::TestWithParam<invalid_case> {};

TEST_P(InvalidScene, FailsWithTheDocumentedCodeAndPointer) {
    const invalid_case& c = GetParam();
    const auto result = protocol::parse_scene(read_file(corpus_dir / "invalid" / c.file));
    ASSERT_FALSE(result.value.has_value()) << c.file << " parsed: " << c.description;
    ASSERT_FALSE(result.faults.empty());
    const auto& first = result.faults.front();
    EXPECT_EQ(protocol::describe(first.code).name, c.code) << c.description << ": " << first.detail;
    EXPECT_EQ(first.pointer.value_or("(none)"), c.pointer) << c.description << ": " << first.detail;
    // The problem document of every invalid scene is valid JSON, whatever bytes it quotes.
    EXPECT_NO_THROW(static_cast<void>(protocol::problem_document(result.faults).dump()));
}

INSTANTIATE_TEST_SUITE_P(Corpus, InvalidScene, ::testing::ValuesIn(load_invalid_cases()),
                         [](const auto& param_info) { return test_name(param_info.param.file); });

class ValidScene : public ::testing::TestWithParam<std::string> {};

TEST_P(ValidScene, ParsesAndItsCanonicalFormParsesToTheSameHash) {
    const auto result = protocol::parse_scene(read_file(corpus_dir / "valid" / GetParam()));
    ASSERT_TRUE(result.value.has_value()) << protocol::problem_document(result.faults).dump(2);
    const auto again = protocol::parse_scene(protocol::canonical_text(*result.value));
    ASSERT_TRUE(again.value.has_value());
    EXPECT_EQ(protocol::content_hash(*again.value), protocol::content_hash(*result.value));
}

INSTANTIATE_TEST_SUITE_P(Corpus, ValidScene, ::testing::ValuesIn(list_json(corpus_dir / "valid")),
                         [](const auto& param_info) { return test_name(param_info.param); });

TEST(SceneCorpus, IsLargeEnoughAndEveryInvalidFileIsInTheManifest) {
    const auto cases = load_invalid_cases();
    EXPECT_GE(cases.size(), 60u);
    EXPECT_GE(list_json(corpus_dir / "valid").size(), 20u);
    std::vector<std::string> listed;
    for (const auto& c : cases) {
        listed.push_back(c.file);
    }
    std::sort(listed.begin(), listed.end());
    EXPECT_EQ(listed, list_json(corpus_dir / "invalid"));
}

} // namespace
