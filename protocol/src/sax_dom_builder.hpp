#pragma once

#include <halfway/protocol/fault.hpp>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace halfway::protocol {

// Builds the JSON document from nlohmann's SAX events so that the parser can refuse what
// nlohmann's DOM parser accepts silently or reports without a place: duplicate keys (the DOM
// parser keeps the last), nesting past a depth limit (checked as containers open, before they
// are filled), and numbers that overflow a double, each with the JSON Pointer of the fault.
// Syntax errors come back as invalid_json with a line and column.
class sax_dom_builder {
public:
    using json = nlohmann::json;

    sax_dom_builder(std::string_view text, std::uint32_t max_depth);

    // Runs the parse; returns the document, or nullopt with fault() set.
    std::optional<json> build();
    const std::optional<fault>& failure() const { return failure_; }

    // The SAX interface of nlohmann::json::sax_parse.
    bool null();
    bool boolean(bool value);
    bool number_integer(json::number_integer_t value);
    bool number_unsigned(json::number_unsigned_t value);
    bool number_float(json::number_float_t value, const std::string& text);
    bool string(std::string& value);
    bool binary(json::binary_t& value);
    bool start_object(std::size_t elements);
    bool key(std::string& value);
    bool end_object();
    bool start_array(std::size_t elements);
    bool end_array();
    bool parse_error(std::size_t position, const std::string& last_token,
                     const nlohmann::detail::exception& error);

private:
    struct frame {
        json* node;
        std::string pending_key; // objects: the key whose value comes next
    };

    json* add(json value);
    bool open(json container);
    std::string slot_pointer() const;      // where the next value goes
    std::string container_pointer() const; // the innermost open container
    bool fail(error_code code, std::string pointer, std::string detail);

    std::string_view text_;
    std::uint32_t max_depth_;
    json root_;
    std::vector<frame> stack_;
    std::optional<fault> failure_;
};

} // namespace halfway::protocol
