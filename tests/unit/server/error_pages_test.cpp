// The pages behind problem documents' type URIs: one per error code, made from the code table,
// in HTML (escaped) or Markdown by Accept.

#include <halfway/protocol/error_code.hpp>
#include <halfway/server/ops/error_pages.hpp>

#include <gtest/gtest.h>

#include <string>

namespace halfway::server {
namespace {

bool contains(const std::string& text, std::string_view part) {
    return text.find(part) != std::string::npos;
}

std::string escaped(std::string_view text) {
    std::string out;
    for (const char c : text) {
        out += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : std::string(1, c);
    }
    return out;
}

TEST(ErrorPages, EveryCodeHasAPageWithTitleStatusMeaningAndRemedy) {
    for (const auto& info : protocol::all_error_codes()) {
        EXPECT_GT(info.meaning.size(), 20u) << info.name;
        EXPECT_GT(info.remedy.size(), 20u) << info.name;
        const auto html = error_page(info, error_page_format::html);
        EXPECT_TRUE(html.starts_with("<!DOCTYPE html>")) << info.name;
        EXPECT_TRUE(contains(html, "<title>" + escaped(info.title))) << info.name;
        EXPECT_TRUE(contains(html, "<code>" + std::string(info.name) + "</code>"));
        EXPECT_TRUE(contains(html, "<strong>" + std::to_string(info.http_status) + "</strong>"));
        EXPECT_TRUE(contains(html, escaped(info.meaning))) << info.name;
        EXPECT_TRUE(contains(html, escaped(info.remedy))) << info.name;
        const auto markdown = error_page(info, error_page_format::markdown);
        EXPECT_TRUE(markdown.starts_with("# " + std::string(info.title))) << markdown;
        EXPECT_TRUE(contains(markdown, "HTTP status: " + std::to_string(info.http_status)));
        EXPECT_TRUE(contains(markdown, info.meaning));
        EXPECT_TRUE(contains(markdown, info.remedy));
    }
}

TEST(ErrorPages, HtmlEscapesTheTableText) {
    // invalid_value's meaning says "far <= near": a raw '<' would open a tag.
    const auto& info = protocol::describe(protocol::error_code::invalid_value);
    ASSERT_TRUE(contains(std::string(info.meaning), "<="));
    const auto html = error_page(info, error_page_format::html);
    EXPECT_TRUE(contains(html, "far &lt;= near"));
    EXPECT_FALSE(contains(html, "far <= near"));
}

TEST(ErrorPages, MarkdownOnlyWhenAskedForAndNotHtml) {
    EXPECT_EQ(negotiate_error_page(""), error_page_format::html);
    EXPECT_EQ(negotiate_error_page("*/*"), error_page_format::html);
    EXPECT_EQ(negotiate_error_page("text/markdown"), error_page_format::markdown);
    EXPECT_EQ(negotiate_error_page("Text/Markdown; charset=utf-8"), error_page_format::markdown);
    EXPECT_EQ(negotiate_error_page("text/plain, text/markdown;q=0.5"), error_page_format::markdown);
    EXPECT_EQ(negotiate_error_page("text/html,application/xhtml+xml,text/markdown;q=0.9"),
              error_page_format::html);
    EXPECT_EQ(media_type(error_page_format::markdown), "text/markdown; charset=utf-8");
    EXPECT_EQ(media_type(error_page_format::html), "text/html; charset=utf-8");
}

} // namespace
} // namespace halfway::server
