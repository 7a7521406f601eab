#pragma once

#include <halfway/protocol/error_code.hpp>

#include <nlohmann/json.hpp>

#include <optional>
#include <span>
#include <string>

namespace halfway::protocol {

// One thing wrong with a request: the code, where in the body (RFC 6901 JSON Pointer; absent
// when the fault has no place, "" for the whole document) and a sentence for people.
struct fault {
    error_code code;
    std::optional<std::string> pointer;
    std::string detail;

    friend bool operator==(const fault&, const fault&) = default;
};

// The RFC 9457 problem document of section 5: type, title, status, detail, code and pointer of
// the first fault, and every fault (the first included) under the extension member "errors".
// Precondition: faults is not empty.
nlohmann::json problem_document(std::span<const fault> faults);

} // namespace halfway::protocol
