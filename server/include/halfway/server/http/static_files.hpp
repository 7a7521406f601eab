#pragma once

// The web front-end's files (halfwayd --static DIR), served safe against path traversal.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace halfway::server {

// The relative path a request path names under the static folder, or nullopt when it is not
// a plain one: it must start with "/", is percent-decoded (a malformed escape is refused), and
// after decoding may contain no NUL or other control character, no backslash, no empty segment
// and no segment that starts with "." (so no "//etc/passwd", no "/%2e%2e/", and no dotfile or
// dot-folder: "/.env", "/.git/config", "/a/.hidden"). "/" and a trailing "/" name index.html.
std::optional<std::string> static_relative_path(std::string_view request_path);

// The Content-Type for a file name by its extension (html, js, css, json, png, svg;
// application/octet-stream otherwise).
std::string_view static_content_type(std::string_view file_name);

struct static_file {
    std::string body;
    std::string_view content_type;
};

// The file `request_path` names under `root` (already canonical), or nullopt: not a plain
// path, no such regular file, or a file whose canonical path (every symlink resolved) is not
// inside `root`. Reads the whole file: the front-end's files are small, and this runs on the
// I/O thread.
std::optional<static_file> load_static_file(const std::filesystem::path& root,
                                            std::string_view request_path);

} // namespace halfway::server
