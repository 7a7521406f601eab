#include <halfway/server/http/http_negotiation.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <vector>

namespace halfway::server {

namespace {

std::string_view trim(std::string_view text) {
    const auto is_space = [](char c) {
        return c == ' ' || c == '\t';
    };
    while (!text.empty() && is_space(text.front())) {
        text.remove_prefix(1);
    }
    while (!text.empty() && is_space(text.back())) {
        text.remove_suffix(1);
    }
    return text;
}

std::string lower(std::string_view text) {
    std::string result(text);
    std::transform(result.begin(), result.end(), result.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return result;
}

std::vector<std::string_view> split(std::string_view text, char separator) {
    std::vector<std::string_view> parts;
    while (true) {
        const auto at = text.find(separator);
        parts.push_back(trim(text.substr(0, at)));
        if (at == std::string_view::npos) {
            return parts;
        }
        text.remove_prefix(at + 1);
    }
}

// q of one Accept element's parameters: 1 without q, 0 for anything malformed.
double quality(const std::vector<std::string_view>& parameters) {
    for (std::size_t i = 1; i < parameters.size(); ++i) {
        const std::string name = lower(trim(parameters[i].substr(0, parameters[i].find('='))));
        if (name != "q" || parameters[i].find('=') == std::string_view::npos) {
            continue;
        }
        const std::string_view value = trim(parameters[i].substr(parameters[i].find('=') + 1));
        // RFC 9110 qvalue: "0" to "0.999", or "1" to "1.000"; parsed by hand to keep to it.
        if (value.empty() || (value[0] != '0' && value[0] != '1')) {
            return 0;
        }
        double q = value[0] == '1' ? 1.0 : 0.0;
        if (value.size() > 1) {
            if (value[1] != '.' || value.size() > 5) {
                return 0;
            }
            double scale = 0.1;
            for (std::size_t k = 2; k < value.size(); ++k) {
                if (!std::isdigit(static_cast<unsigned char>(value[k]))) {
                    return 0;
                }
                q += scale * (value[k] - '0');
                scale /= 10;
            }
        }
        return std::min(q, 1.0);
    }
    return 1;
}

} // namespace

bool is_json_media_type(std::string_view content_type) {
    return lower(trim(content_type.substr(0, content_type.find(';')))) == "application/json";
}

namespace {

struct format_score {
    double q = -1; // -1: no range matched
    int specificity = -1;
};

// Each supported format's q under `accept` (not empty), from its most specific matching range
// (RFC 9110 12.5.1).
std::vector<format_score> score_formats(std::string_view accept) {
    const auto supported_formats = renderer::all_formats();
    std::vector<format_score> scores(supported_formats.size());
    for (const std::string_view element : split(accept, ',')) {
        if (element.empty()) {
            continue;
        }
        const auto parameters = split(element, ';');
        const std::string range = lower(parameters.front());
        const double q = quality(parameters);
        for (std::size_t i = 0; i < supported_formats.size(); ++i) {
            const std::string_view type = renderer::media_type(supported_formats[i]);
            int specificity = -1;
            if (range == type) {
                specificity = 2;
            } else if (range == "image/*") {
                specificity = 1;
            } else if (range == "*/*") {
                specificity = 0;
            }
            if (specificity > scores[i].specificity) {
                scores[i] = {q, specificity};
            }
        }
    }
    return scores;
}

} // namespace

std::optional<renderer::image_format> negotiate_format(std::string_view accept) {
    if (trim(accept).empty()) {
        return renderer::image_format::png;
    }
    const auto supported_formats = renderer::all_formats();
    const auto scores = score_formats(accept);
    std::optional<std::size_t> best;
    for (std::size_t i = 0; i < supported_formats.size(); ++i) {
        if (scores[i].q <= 0) {
            continue;
        }
        if (!best || scores[i].q > scores[*best].q ||
            (scores[i].q == scores[*best].q && scores[i].specificity > scores[*best].specificity)) {
            best = i;
        }
    }
    if (!best) {
        return std::nullopt;
    }
    return supported_formats[*best];
}

bool accepts(std::string_view accept, renderer::image_format format) {
    if (trim(accept).empty()) {
        return true;
    }
    const auto supported_formats = renderer::all_formats();
    const auto scores = score_formats(accept);
    for (std::size_t i = 0; i < supported_formats.size(); ++i) {
        if (supported_formats[i] == format) {
            return scores[i].q > 0;
        }
    }
    return false;
}

std::string supported_media_types() {
    std::string text;
    for (const auto format : renderer::all_formats()) {
        text += text.empty() ? "" : ", ";
        text += renderer::media_type(format);
    }
    return text;
}

std::string make_etag(std::string_view content_hash, renderer::image_format format,
                      std::optional<std::uint32_t> quality, std::string_view renderer_version) {
    std::string tag = "\"";
    tag += content_hash;
    tag += ';';
    tag += renderer::format_name(format);
    if (quality) {
        tag += "-q" + std::to_string(*quality);
    }
    tag += ';';
    tag += renderer_version;
    tag += '"';
    return tag;
}

bool if_none_match_matches(std::string_view if_none_match, std::string_view etag) {
    for (std::string_view candidate : split(if_none_match, ',')) {
        if (candidate == "*") {
            return true;
        }
        if (candidate.substr(0, 2) == "W/") {
            candidate.remove_prefix(2);
        }
        if (candidate == etag) {
            return true;
        }
    }
    return false;
}

std::optional<std::uint32_t> parse_deadline_ms(std::string_view text, std::uint32_t limit) {
    std::uint64_t asked = 0;
    const auto* const end = text.data() + text.size();
    // from_chars takes neither a sign nor spaces, and an empty text is an error to it.
    const auto [stop, error] = std::from_chars(text.data(), end, asked);
    if (error != std::errc{} || stop != end || asked < 1 || asked > limit) {
        return std::nullopt;
    }
    return static_cast<std::uint32_t>(asked);
}

} // namespace halfway::server
