#pragma once

// Helpers shared by the protocol tests: parse a scene from text and look at the outcome.

#include <halfway/protocol/parse.hpp>

#include <gtest/gtest.h>

#include <string>
#include <string_view>

namespace halfway::test {

inline protocol::scene parse_valid(std::string_view text, const protocol::limits& bounds = {}) {
    auto result = protocol::parse_scene(text, bounds);
    if (!result.value) {
        ADD_FAILURE() << "expected a valid scene, got "
                      << protocol::problem_document(result.faults).dump(2) << "\nfor " << text;
        return {};
    }
    return *result.value;
}

// The first fault of an invalid scene; a failure when the scene parses.
inline protocol::fault first_fault(std::string_view text, const protocol::limits& bounds = {}) {
    auto result = protocol::parse_scene(text, bounds);
    if (result.value || result.faults.empty()) {
        ADD_FAILURE() << "expected a fault for " << text;
        return {protocol::error_code::render_failed, std::nullopt, "(none)"};
    }
    return result.faults.front();
}

inline std::string code_name(protocol::error_code code) {
    return std::string(protocol::describe(code).name);
}

// Asserts the first fault's code and pointer.
#define EXPECT_FAULT(text, expected_code, expected_pointer)                                        \
    do {                                                                                           \
        const auto fault_ = ::halfway::test::first_fault(text);                                    \
        EXPECT_EQ(::halfway::test::code_name(fault_.code), expected_code) << fault_.detail;        \
        EXPECT_EQ(fault_.pointer.value_or("(none)"), expected_pointer) << fault_.detail;           \
    } while (false)

} // namespace halfway::test
