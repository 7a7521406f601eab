#include <halfway/server/ops/error_pages.hpp>

namespace halfway::server {

namespace {

std::string escape_html(std::string_view text) {
    std::string escaped;
    escaped.reserve(text.size());
    for (const char c : text) {
        switch (c) {
        case '<':
            escaped += "&lt;";
            break;
        case '>':
            escaped += "&gt;";
            break;
        case '&':
            escaped += "&amp;";
            break;
        case '"':
            escaped += "&quot;";
            break;
        default:
            escaped += c;
        }
    }
    return escaped;
}

// The media range's type/subtype, lower case, without parameters or spaces.
std::string media_range(std::string_view item) {
    item = item.substr(0, item.find(';'));
    std::string range;
    for (const char c : item) {
        if (c != ' ' && c != '\t') {
            range += (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
        }
    }
    return range;
}

} // namespace

error_page_format negotiate_error_page(std::string_view accept) {
    bool markdown = false;
    bool html = false;
    while (!accept.empty()) {
        const auto comma = accept.find(',');
        const auto range = media_range(accept.substr(0, comma));
        markdown = markdown || range == "text/markdown";
        html = html || range == "text/html";
        accept = comma == std::string_view::npos ? std::string_view() : accept.substr(comma + 1);
    }
    return markdown && !html ? error_page_format::markdown : error_page_format::html;
}

std::string_view media_type(error_page_format format) {
    return format == error_page_format::markdown ? "text/markdown; charset=utf-8"
                                                 : "text/html; charset=utf-8";
}

std::string error_page(const protocol::error_code_info& info, error_page_format format) {
    const std::string name(info.name);
    const std::string status = std::to_string(info.http_status);
    if (format == error_page_format::markdown) {
        return "# " + std::string(info.title) + " (`" + name + "`)\n\nHTTP status: " + status +
               "\n\n## What it means\n\n" + std::string(info.meaning) + "\n\n## What to do\n\n" +
               std::string(info.remedy) +
               "\n\nEvery halfway error is a problem document (RFC 9457) whose `type` is "
               "`/errors/" +
               name + "`; docs/protocol.md section 5 lists every code.\n";
    }
    const std::string title = escape_html(info.title);
    return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" +
           title + " (" + name + ") - halfway</title>\n</head>\n<body>\n<h1>" + title + " <code>" +
           name + "</code></h1>\n<p>HTTP status: <strong>" + status +
           "</strong></p>\n<h2>What it means</h2>\n<p>" + escape_html(info.meaning) +
           "</p>\n<h2>What to do</h2>\n<p>" + escape_html(info.remedy) +
           "</p>\n<p>Every halfway error is a problem document (RFC 9457) whose <code>type</code> "
           "is <code>/errors/" +
           name + "</code>; docs/protocol.md section 5 lists every code.</p>\n</body>\n</html>\n";
}

} // namespace halfway::server
