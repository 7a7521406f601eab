// libFuzzer target for the scene parser: any bytes give exactly one of a scene and faults, a
// scene's canonical form parses back to itself, faults make a valid problem document, and the
// parse through a mesh cache gives the same result as the plain one. Built with clang and
// libFuzzer under HALFWAY_FUZZ (tests/fuzz/fuzz.sh); built with the project's compiler into
// fuzz_parse_scene_replay, which runs the stored corpus as a plain CTest test (so a crash the
// fuzzer once found stays fixed).

#include "fuzz_check.hpp"

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/mesh_cache.hpp>
#include <halfway/protocol/parse.hpp>

#include <cstddef>
#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    namespace protocol = halfway::protocol;
    using halfway::fuzz::require;
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const auto result = protocol::parse_scene(text);
    require(result.value.has_value() != !result.faults.empty(),
            "exactly one of a scene and faults");
    require(result.faults.size() <= protocol::max_reported_faults, "at most 16 faults");
    if (result.value) {
        const std::string canonical = protocol::canonical_text(*result.value);
        const auto again = protocol::parse_scene(canonical);
        require(again.value.has_value(), "the canonical form is a valid scene");
        require(protocol::canonical_text(*again.value) == canonical,
                "the canonical form parses back to itself");
        require(protocol::content_hash(*again.value) == protocol::content_hash(*result.value),
                "the canonical form has the scene's content hash");
    } else {
        // dump() throws (and so aborts) if a detail is not valid UTF-8.
        static_cast<void>(protocol::problem_document(result.faults).dump());
    }
    // Inputs this small never reach mesh_cache::min_text_bytes, so this covers the pre-scan
    // and the miss path; mesh_spans_fuzzer inflates its inputs to reach the hit path.
    protocol::mesh_cache meshes(64u << 20);
    halfway::fuzz::require_same_result(result, protocol::parse_scene(text, {}, &meshes),
                                       "a parse through the mesh cache is the plain parse");
    return 0;
}
