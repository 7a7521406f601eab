#include <halfway/server/http/static_files.hpp>

#include <algorithm>
#include <array>
#include <fstream>
#include <sstream>
#include <system_error>
#include <utility>

namespace halfway::server {

namespace {

int hex_value(char c) {
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

std::optional<std::string> percent_decode(std::string_view text) {
    std::string decoded;
    decoded.reserve(text.size());
    for (std::size_t i = 0; i < text.size(); ++i) {
        if (text[i] != '%') {
            decoded += text[i];
            continue;
        }
        if (i + 2 >= text.size()) {
            return std::nullopt;
        }
        const int high = hex_value(text[i + 1]);
        const int low = hex_value(text[i + 2]);
        if (high < 0 || low < 0) {
            return std::nullopt;
        }
        decoded += static_cast<char>(high * 16 + low);
        i += 2;
    }
    return decoded;
}

// Whether `inner` (canonical) is `root` (canonical) or below it, compared by path components
// so that /srv/web2 is not inside /srv/web.
bool is_inside(const std::filesystem::path& root, const std::filesystem::path& inner) {
    auto r = root.begin();
    auto i = inner.begin();
    for (; r != root.end(); ++r, ++i) {
        if (r->empty()) {
            // A trailing separator of root is an empty last component.
            continue;
        }
        if (i == inner.end() || *r != *i) {
            return false;
        }
    }
    return true;
}

} // namespace

std::optional<std::string> static_relative_path(std::string_view request_path) {
    if (request_path.empty() || request_path.front() != '/') {
        return std::nullopt;
    }
    auto decoded = percent_decode(request_path.substr(1));
    if (!decoded) {
        return std::nullopt;
    }
    std::string relative = std::move(*decoded);
    if (std::any_of(relative.begin(), relative.end(), [](char c) {
            return c == '\\' || static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
        })) {
        return std::nullopt;
    }
    if (relative.empty() || relative.back() == '/') {
        relative += "index.html";
    }
    // Every segment must be a plain name: no empty one (which would make "//etc/passwd" an
    // absolute path once joined), and none that starts with "." (".", "..", and the dotfiles a
    // folder may hold without meaning to publish them: .env, .git/config, .htpasswd).
    std::size_t start = 0;
    while (start <= relative.size()) {
        const std::size_t end = std::min(relative.find('/', start), relative.size());
        const std::string_view segment(relative.data() + start, end - start);
        if (segment.empty() || segment.front() == '.') {
            return std::nullopt;
        }
        start = end + 1;
    }
    return relative;
}

std::string_view static_content_type(std::string_view file_name) {
    static constexpr std::array<std::pair<std::string_view, std::string_view>, 7> types{{
        {".html", "text/html; charset=utf-8"},
        {".js", "text/javascript; charset=utf-8"},
        {".css", "text/css; charset=utf-8"},
        {".json", "application/json"},
        {".png", "image/png"},
        {".svg", "image/svg+xml"},
        {".txt", "text/plain; charset=utf-8"},
    }};
    for (const auto& [extension, type] : types) {
        if (file_name.size() > extension.size() &&
            file_name.substr(file_name.size() - extension.size()) == extension) {
            return type;
        }
    }
    return "application/octet-stream";
}

std::optional<static_file> load_static_file(const std::filesystem::path& root,
                                            std::string_view request_path) {
    const auto relative = static_relative_path(request_path);
    if (!relative) {
        return std::nullopt;
    }
    std::error_code ec;
    // canonical() resolves every symlink, so a link that leaves the folder is caught by
    // is_inside below rather than followed.
    const auto resolved = std::filesystem::canonical(root / *relative, ec);
    if (ec || !is_inside(root, resolved) || !std::filesystem::is_regular_file(resolved, ec)) {
        return std::nullopt;
    }
    std::ifstream file(resolved, std::ios::binary);
    if (!file) {
        return std::nullopt;
    }
    std::ostringstream contents;
    contents << file.rdbuf();
    if (file.bad()) {
        return std::nullopt;
    }
    return static_file{std::move(contents).str(),
                       static_content_type(resolved.filename().native())};
}

} // namespace halfway::server
