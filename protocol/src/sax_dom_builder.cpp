#include "sax_dom_builder.hpp"

#include "json_path.hpp"

#include <algorithm>

namespace halfway::protocol {

namespace {

// nlohmann's messages quote the offending bytes, which may be invalid UTF-8; a problem
// document must stay valid JSON, so anything outside printable ASCII is written as \xNN.
std::string printable(std::string_view text) {
    static constexpr char digits[] = "0123456789ABCDEF";
    std::string out;
    for (unsigned char c : text) {
        if (c >= 0x20 && c < 0x7f) {
            out += static_cast<char>(c);
        } else {
            out += "\\x";
            out += digits[c >> 4];
            out += digits[c & 0xf];
        }
    }
    return out;
}

// nlohmann's own line and column counting (lexer::get): a newline ends a line and resets
// the column, the end of input counts as one character read.
std::string line_and_column(std::string_view text, std::size_t chars_read) {
    const std::size_t end = std::min(chars_read, text.size());
    std::size_t line = 1;
    std::size_t line_start = 0;
    for (std::size_t i = 0; i < end; ++i) {
        if (text[i] == '\n') {
            ++line;
            line_start = i + 1;
        }
    }
    return "line " + std::to_string(line) + ", column " + std::to_string(chars_read - line_start);
}

// "[json.exception.parse_error.101] parse error at line 1, column 8: syntax error ..." ->
// "syntax error ..."; the position is recomputed above, from the text itself.
std::string_view reason_of(std::string_view what) {
    const auto column = what.find("column ");
    const auto colon = what.find(": ", column == std::string_view::npos ? 0 : column);
    return colon == std::string_view::npos ? what : what.substr(colon + 2);
}

} // namespace

sax_dom_builder::sax_dom_builder(std::string_view text, std::uint32_t max_depth)
    : text_(text), max_depth_(max_depth) {}

std::optional<nlohmann::json> sax_dom_builder::build() {
    const bool complete =
        json::sax_parse(text_.begin(), text_.end(), this, nlohmann::json::input_format_t::json,
                        /*strict=*/true, /*ignore_comments=*/false);
    if (!complete || failure_) {
        if (!failure_) {
            fail(error_code::invalid_json, "", "the document ended early");
        }
        return std::nullopt;
    }
    return std::move(root_);
}

std::string sax_dom_builder::container_pointer() const {
    // Rebuilt on failure only: the frames know their own keys, and array positions are the
    // sizes of their parents at the time the child was added, i.e. size() - 1 now.
    std::string pointer;
    for (std::size_t i = 1; i < stack_.size(); ++i) {
        const frame& parent = stack_[i - 1];
        if (parent.node->is_array()) {
            pointer += '/' + std::to_string(parent.node->size() - 1);
        } else {
            pointer += '/' + escape_pointer_token(parent.pending_key);
        }
    }
    return pointer;
}

std::string sax_dom_builder::slot_pointer() const {
    if (stack_.empty()) {
        return "";
    }
    const frame& top = stack_.back();
    if (top.node->is_array()) {
        return container_pointer() + '/' + std::to_string(top.node->size());
    }
    return container_pointer() + '/' + escape_pointer_token(top.pending_key);
}

bool sax_dom_builder::fail(error_code code, std::string pointer, std::string detail) {
    if (!failure_) {
        failure_ = fault{code, std::move(pointer), std::move(detail)};
    }
    return false;
}

nlohmann::json* sax_dom_builder::add(json value) {
    if (stack_.empty()) {
        root_ = std::move(value);
        return &root_;
    }
    frame& top = stack_.back();
    if (top.node->is_array()) {
        top.node->push_back(std::move(value));
        return &top.node->back();
    }
    // Pointers into the parent stay valid while this child is open: only the innermost
    // container grows, and std::map never moves its elements.
    return &((*top.node)[top.pending_key] = std::move(value));
}

bool sax_dom_builder::open(json container) {
    if (stack_.size() >= max_depth_) {
        return fail(error_code::too_large, slot_pointer(),
                    "nesting deeper than " + std::to_string(max_depth_) +
                        " objects and arrays (limit max_json_depth)");
    }
    json* node = add(std::move(container));
    stack_.push_back(frame{node, {}});
    return true;
}

bool sax_dom_builder::null() {
    return add(nullptr), true;
}
bool sax_dom_builder::boolean(bool value) {
    return add(value), true;
}
bool sax_dom_builder::number_integer(json::number_integer_t value) {
    return add(value), true;
}
bool sax_dom_builder::number_unsigned(json::number_unsigned_t value) {
    return add(value), true;
}
bool sax_dom_builder::number_float(json::number_float_t value, const std::string&) {
    return add(value), true;
}
bool sax_dom_builder::string(std::string& value) {
    return add(std::move(value)), true;
}
bool sax_dom_builder::binary(json::binary_t&) {
    return fail(error_code::invalid_json, slot_pointer(), "binary values are not JSON");
}
bool sax_dom_builder::start_object(std::size_t) {
    return open(json::object());
}
bool sax_dom_builder::start_array(std::size_t) {
    return open(json::array());
}

bool sax_dom_builder::key(std::string& value) {
    frame& top = stack_.back();
    top.pending_key = std::move(value);
    if (top.node->contains(top.pending_key)) {
        return fail(error_code::invalid_json, slot_pointer(),
                    "duplicate key \"" + printable(top.pending_key) + "\"");
    }
    return true;
}

bool sax_dom_builder::end_object() {
    stack_.pop_back();
    return true;
}

bool sax_dom_builder::end_array() {
    stack_.pop_back();
    return true;
}

bool sax_dom_builder::parse_error(std::size_t position, const std::string& last_token,
                                  const nlohmann::detail::exception& error) {
    // id 406: the lexer read a number that overflows a double (1e400). That is a value the
    // scene cannot hold, at a known place, not a syntax error.
    if (error.id == 406) {
        return fail(error_code::invalid_value, slot_pointer(),
                    "number " + printable(last_token) + " is out of range for a double");
    }
    return fail(error_code::invalid_json, container_pointer(),
                line_and_column(text_, position) + ": " + printable(reason_of(error.what())));
}

} // namespace halfway::protocol
