#include "json_path.hpp"

namespace halfway::protocol {

std::string escape_pointer_token(std::string_view token) {
    std::string escaped;
    escaped.reserve(token.size());
    for (char c : token) {
        if (c == '~') {
            escaped += "~0";
        } else if (c == '/') {
            escaped += "~1";
        } else {
            escaped += c;
        }
    }
    return escaped;
}

std::string json_path::pointer() const {
    std::string result;
    for (const auto& segment : segments_) {
        result += '/';
        if (const auto* key = std::get_if<std::string>(&segment)) {
            result += escape_pointer_token(*key);
        } else {
            result += std::to_string(std::get<std::size_t>(segment));
        }
    }
    return result;
}

std::string json_path::dotted() const {
    std::string result;
    for (const auto& segment : segments_) {
        if (const auto* key = std::get_if<std::string>(&segment)) {
            if (!result.empty()) {
                result += '.';
            }
            result += *key;
        } else {
            result += '[' + std::to_string(std::get<std::size_t>(segment)) + ']';
        }
    }
    return result.empty() ? std::string("(scene)") : result;
}

} // namespace halfway::protocol
