// static_relative_path: which request paths name a file under --static, and which are refused
// (traversal, control characters, dotfiles and dot-folders).

#include <halfway/server/http/static_files.hpp>

#include <gtest/gtest.h>

#include <string_view>

namespace halfway::server {
namespace {

TEST(StaticRelativePath, PlainPathsAndIndex) {
    EXPECT_EQ(static_relative_path("/"), "index.html");
    EXPECT_EQ(static_relative_path("/index.html"), "index.html");
    EXPECT_EQ(static_relative_path("/css/site.css"), "css/site.css");
    EXPECT_EQ(static_relative_path("/docs/"), "docs/index.html");
    EXPECT_EQ(static_relative_path("/a%20b.txt"), "a b.txt");
    // A dot inside or at the end of a name is no dotfile.
    EXPECT_EQ(static_relative_path("/app.min.js"), "app.min.js");
    EXPECT_EQ(static_relative_path("/v1./x."), "v1./x.");
}

TEST(StaticRelativePath, RefusesTraversalAndControlCharacters) {
    for (const std::string_view path :
         {"", "index.html", "//etc/passwd", "/../x", "/%2e%2e/x", "/..%2fx", "/./x", "/a/../b",
          "/a\\b", "/a%5cb", "/a%00b", "/a%0ab", "/%zz", "/%2", "/a//b"}) {
        EXPECT_EQ(static_relative_path(path), std::nullopt) << path;
    }
}

TEST(StaticRelativePath, RefusesDotfilesAndDotFolders) {
    for (const std::string_view path :
         {"/.env", "/.git/config", "/.git/", "/a/.hidden", "/a/.hidden/b.txt", "/.htpasswd",
          "/%2eenv", "/a/%2Ehidden", "/.well-known/x", "/..."}) {
        EXPECT_EQ(static_relative_path(path), std::nullopt) << path;
    }
}

} // namespace
} // namespace halfway::server
