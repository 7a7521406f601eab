// libFuzzer target for the header parsers of
// server/include/halfway/server/http/http_negotiation.hpp. The input is a header value, then
// optionally a newline and an entity tag (a header value cannot hold a newline, so the split loses
// nothing). Properties:
//   - negotiate_format and accepts agree: the negotiated format is accepted, and nothing is
//     negotiated exactly when no supported format is accepted; an empty Accept is png;
//   - is_json_media_type ignores letter case, as media types do;
//   - If-None-Match matches "*" and the tag itself, with or without W/, and a list that ends
//     in the tag;
//   - parse_deadline_ms gives a value exactly for a string of digits whose number is from 1 to
//     the limit, and that value is the number.
// Only http_negotiation.cpp is compiled in (no Beast, no Asio).

#include "fuzz_check.hpp"

#include <halfway/server/http/http_negotiation.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

namespace {

namespace renderer = halfway::renderer;
namespace server = halfway::server;
using halfway::fuzz::require;

const auto formats = renderer::all_formats();

bool is_blank(std::string_view text) {
    return text.find_first_not_of(" \t") == std::string_view::npos;
}

void check_accept(std::string_view accept) {
    const auto chosen = server::negotiate_format(accept);
    if (is_blank(accept)) {
        require(chosen == renderer::image_format::png, "an empty Accept is png");
    }
    const bool any = std::any_of(formats.begin(), formats.end(),
                                 [&](auto format) { return server::accepts(accept, format); });
    require(chosen.has_value() == any, "a format is negotiated exactly when one is accepted");
    if (chosen) {
        require(server::accepts(accept, *chosen), "the negotiated format is accepted");
    }
}

void check_media_type(std::string_view content_type) {
    std::string upper(content_type);
    std::transform(upper.begin(), upper.end(), upper.begin(),
                   [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
    require(server::is_json_media_type(content_type) == server::is_json_media_type(upper),
            "a media type is the same in any letter case");
}

void check_if_none_match(std::string_view value, std::string_view etag) {
    static_cast<void>(server::if_none_match_matches(value, etag));
    require(server::if_none_match_matches("*", etag), "* matches any tag");
    // The list is split at commas and its elements trimmed of spaces and tabs, and W/ marks a
    // weak tag: a tag with any of these is not one the daemon makes (make_etag) or a list can
    // name.
    if (etag.empty() || etag.starts_with("W/") || etag.find(',') != std::string_view::npos ||
        etag.front() == ' ' || etag.front() == '\t' || etag.back() == ' ' || etag.back() == '\t') {
        return;
    }
    require(server::if_none_match_matches(etag, etag), "a tag matches itself");
    require(server::if_none_match_matches("W/" + std::string(etag), etag),
            "a weak tag matches its strong form");
    require(server::if_none_match_matches(std::string(value) + ", " + std::string(etag), etag),
            "a list that ends in the tag matches it");
}

// What parse_deadline_ms must give, computed another way: digits only, leading zeros allowed,
// the number from 1 to limit.
std::optional<std::uint32_t> expected_deadline(std::string_view text, std::uint32_t limit) {
    if (text.empty()) {
        return std::nullopt;
    }
    std::uint64_t number = 0;
    for (const char c : text) {
        if (c < '0' || c > '9') {
            return std::nullopt;
        }
        number = number * 10 + static_cast<std::uint64_t>(c - '0');
        if (number > limit) {
            return std::nullopt; // only grows from here
        }
    }
    if (number < 1) {
        return std::nullopt;
    }
    return static_cast<std::uint32_t>(number);
}

void check_deadline(std::string_view text, std::uint32_t limit) {
    require(server::parse_deadline_ms(text, limit) == expected_deadline(text, limit),
            "a deadline is exactly a number of digits from 1 to the limit");
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view input(reinterpret_cast<const char*>(data), size);
    const auto newline = input.find('\n');
    const std::string_view value = input.substr(0, newline);
    const std::string etag =
        newline == std::string_view::npos
            ? server::make_etag("sha256:" + std::string(64, '0'), renderer::image_format::png,
                                std::nullopt, "halfway-0.1.0")
            : std::string(input.substr(newline + 1));

    check_accept(value);
    check_media_type(value);
    check_if_none_match(value, etag);
    for (const std::uint32_t limit :
         {std::uint32_t{1}, std::uint32_t{30'000}, std::numeric_limits<std::uint32_t>::max()}) {
        check_deadline(value, limit);
    }
    // A limit taken from the input as well, so that every boundary is reachable.
    check_deadline(value, static_cast<std::uint32_t>(size * 997));
    return 0;
}
