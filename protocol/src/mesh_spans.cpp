#include "mesh_spans.hpp"

#include <optional>

namespace halfway::protocol {

namespace {

class structure_scanner {
public:
    explicit structure_scanner(std::string_view text) : text_(text) {}

    std::size_t position() const { return at_; }

    void skip_whitespace() {
        while (at_ < text_.size() && (text_[at_] == ' ' || text_[at_] == '\t' ||
                                      text_[at_] == '\n' || text_[at_] == '\r')) {
            ++at_;
        }
    }
    bool next_is(char c) {
        skip_whitespace();
        return at_ < text_.size() && text_[at_] == c;
    }
    bool take(char c) {
        if (!next_is(c)) {
            return false;
        }
        ++at_;
        return true;
    }
    // A string's raw text between its quotes (escapes left as they are: a key spelled with
    // escapes is simply not recognized, and the full parse still reads it right).
    std::optional<std::string_view> string() {
        if (!next_is('"')) {
            return std::nullopt;
        }
        const std::size_t start = ++at_;
        while (at_ < text_.size()) {
            const char c = text_[at_];
            if (c == '"') {
                return text_.substr(start, at_++ - start);
            }
            at_ += c == '\\' ? 2 : 1;
        }
        return std::nullopt;
    }
    bool skip_value() {
        skip_whitespace();
        if (at_ >= text_.size()) {
            return false;
        }
        const char first = text_[at_];
        if (first == '"') {
            return string().has_value();
        }
        if (first == '{' || first == '[') {
            std::size_t depth = 0;
            while (at_ < text_.size()) {
                const char c = text_[at_];
                if (c == '"') {
                    if (!string()) {
                        return false;
                    }
                    continue;
                }
                if (c == '{' || c == '[') {
                    ++depth;
                } else if ((c == '}' || c == ']') && --depth == 0) {
                    ++at_;
                    return true;
                }
                ++at_;
            }
            return false;
        }
        while (at_ < text_.size() && text_[at_] != ',' && text_[at_] != '}' && text_[at_] != ']' &&
               text_[at_] != ' ' && text_[at_] != '\t' && text_[at_] != '\n' &&
               text_[at_] != '\r') {
            ++at_;
        }
        return true;
    }

private:
    std::string_view text_;
    std::size_t at_ = 0;
};

// One element of "objects": the span of its "mesh", if it is an object that has one.
bool scan_object(structure_scanner& scan, std::size_t index, std::vector<mesh_span>& spans) {
    if (!scan.take('{')) {
        return scan.skip_value();
    }
    if (scan.take('}')) {
        return true;
    }
    bool has_mesh = false;
    do {
        const auto key = scan.string();
        if (!key || !scan.take(':')) {
            return false;
        }
        scan.skip_whitespace();
        const std::size_t begin = scan.position();
        if (!scan.skip_value()) {
            return false;
        }
        if (*key == "mesh") {
            if (has_mesh) {
                return false;
            }
            has_mesh = true;
            spans.push_back({index, begin, scan.position()});
        }
    } while (scan.take(','));
    return scan.take('}');
}

bool scan_objects(structure_scanner& scan, std::vector<mesh_span>& spans) {
    if (!scan.take('[')) {
        return scan.skip_value();
    }
    if (scan.take(']')) {
        return true;
    }
    std::size_t index = 0;
    do {
        if (!scan_object(scan, index++, spans)) {
            return false;
        }
    } while (scan.take(','));
    return scan.take(']');
}

} // namespace

std::vector<mesh_span> find_mesh_spans(std::string_view text) {
    structure_scanner scan(text);
    std::vector<mesh_span> spans;
    if (!scan.take('{')) {
        return {};
    }
    if (scan.take('}')) {
        return {};
    }
    bool seen_objects = false;
    do {
        const auto key = scan.string();
        if (!key || !scan.take(':')) {
            return {};
        }
        if (*key == "objects") {
            if (seen_objects || !scan_objects(scan, spans)) {
                return {};
            }
            seen_objects = true;
        } else if (!scan.skip_value()) {
            return {};
        }
    } while (scan.take(','));
    if (!scan.take('}')) {
        return {};
    }
    return spans;
}

} // namespace halfway::protocol
