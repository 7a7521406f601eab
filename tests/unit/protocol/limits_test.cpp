#include <halfway/protocol/limits.hpp>

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

namespace {

namespace protocol = halfway::protocol;

TEST(Limits, DocsTableStatesEveryDefault) {
    std::ifstream file(HALFWAY_SOURCE_DIR "/docs/limits.md");
    ASSERT_TRUE(file) << "docs/limits.md is missing";
    std::stringstream text;
    text << file.rdbuf();
    const auto defaults = protocol::to_json(protocol::limits{});
    for (const auto& field : protocol::limit_fields()) {
        const std::string row = "| `" + std::string(field.name) + "` | " +
                                defaults.at(std::string(field.name)).dump() + " |";
        // A double default such as 1e6 is written as an integer in the table.
        const double value = defaults.at(std::string(field.name)).get<double>();
        const std::string row_integer = "| `" + std::string(field.name) + "` | " +
                                        std::to_string(static_cast<long long>(value)) + " |";
        EXPECT_TRUE(text.str().find(row) != std::string::npos ||
                    text.str().find(row_integer) != std::string::npos)
            << "docs/limits.md has no row " << row;
    }
}

TEST(Limits, EveryFieldIsReportedOnce) {
    const auto values = protocol::to_json(protocol::limits{});
    EXPECT_EQ(values.size(), protocol::limit_fields().size());
    EXPECT_EQ(values.at("max_width"), 8192);
    EXPECT_EQ(values.at("max_shininess"), 1e6);
}

TEST(Limits, SetFromTextAcceptsOnlyWholePositiveValues) {
    protocol::limits l;
    EXPECT_EQ(protocol::set_limit(l, "max_width", "1024"), "");
    EXPECT_EQ(l.max_width, 1024u);
    EXPECT_EQ(protocol::set_limit(l, "max_shininess", "2.5e3"), "");
    EXPECT_EQ(l.max_shininess, 2500.0);
    for (const char* bad : {"", "-1", "0", "12x", "1.5", "4294967296", " 7"}) {
        EXPECT_NE(protocol::set_limit(l, "max_width", bad), "") << bad;
    }
    EXPECT_EQ(l.max_width, 1024u) << "a rejected value must leave the limit as it was";
    EXPECT_NE(protocol::set_limit(l, "max_shininess", "inf"), "");
    EXPECT_NE(protocol::set_limit(l, "no_such_limit", "1"), "");
}

} // namespace
