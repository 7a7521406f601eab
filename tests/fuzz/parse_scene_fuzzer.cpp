// libFuzzer target for the scene parser. Built with clang by tests/fuzz/fuzz.sh for real
// fuzzing; built with the project's compiler into fuzz_replay, which runs the stored corpus as a
// plain CTest test (so a crash the fuzzer once found stays fixed).

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/parse.hpp>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    namespace protocol = halfway::protocol;
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const auto result = protocol::parse_scene(text);
    if (result.value.has_value() == !result.faults.empty()) {
        std::abort(); // exactly one of a scene and faults
    }
    if (result.value) {
        // The canonical form must parse back to itself.
        const std::string canonical = protocol::canonical_text(*result.value);
        const auto again = protocol::parse_scene(canonical);
        if (!again.value || protocol::canonical_text(*again.value) != canonical) {
            std::abort();
        }
    } else {
        // Throws (and so aborts) if a detail is not valid UTF-8.
        static_cast<void>(protocol::problem_document(result.faults).dump());
    }
    return 0;
}
