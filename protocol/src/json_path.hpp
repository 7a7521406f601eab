#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace halfway::protocol {

// Where the parser is inside the request body, rendered two ways: as the RFC 6901 JSON Pointer
// that problem documents carry, and as the dotted path ("lights[0].attenuation") that starts
// their human-readable detail.
class json_path {
public:
    void push(std::string_view key) { segments_.emplace_back(std::string(key)); }
    void push(std::size_t index) { segments_.emplace_back(index); }
    void pop() { segments_.pop_back(); }
    std::size_t depth() const { return segments_.size(); }

    std::string pointer() const;
    std::string dotted() const;

private:
    std::vector<std::variant<std::string, std::size_t>> segments_;
};

// RFC 6901 escaping of one reference token: "~" becomes "~0" and "/" becomes "~1".
std::string escape_pointer_token(std::string_view token);

} // namespace halfway::protocol
