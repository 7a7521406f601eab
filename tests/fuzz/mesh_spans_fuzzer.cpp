// libFuzzer target for the mesh cache's structural pre-scan (protocol/src/mesh_spans.hpp) and
// the parse path that substitutes cached meshes (parse_scene with a mesh_cache).
//
// The input is one or two scenes, A and B, split at the first NUL byte. Every '~' in them (the
// first few) becomes mesh_cache::min_text_bytes of spaces, so that a small input can still hold
// a mesh large enough to be cached: '~' is not JSON outside a string, and spaces inside a
// value keep its meaning while growing its text. Then:
//   - the spans lie in the text, in order, without overlap, each at the start of a value;
//   - for a valid scene, each span is exactly the JSON value of that object's "mesh", and,
//     when the text has no escapes that could hide a "mesh" key, every object's mesh is found;
//   - A through a cache (once to fill it, once to hit it), then B through the same cache (hits
//     on A's meshes in another scene and at other object indices), then B under a
//     max_face_vertices of 3 (a mesh cached under the default limit must not be taken) all
//     give exactly what a plain parse of the same text gives: faults, scene and content hash.

#include "fuzz_check.hpp"
#include "mesh_spans.hpp"

#include <halfway/protocol/mesh_cache.hpp>
#include <halfway/protocol/parse.hpp>

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace {

namespace protocol = halfway::protocol;
using halfway::fuzz::require;
using halfway::fuzz::require_same_result;

constexpr std::size_t max_inflations = 3;

std::string inflate(std::string_view text) {
    std::string grown;
    std::size_t inflations = 0;
    for (const char c : text) {
        if (c == '~' && inflations < max_inflations) {
            grown.append(protocol::mesh_cache::min_text_bytes, ' ');
            ++inflations;
        } else {
            grown += c;
        }
    }
    return grown;
}

bool is_whitespace(char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

void check_spans(const std::string& text, const protocol::parse_result& plain) {
    const auto spans = protocol::find_mesh_spans(text);
    for (std::size_t i = 0; i < spans.size(); ++i) {
        const auto& span = spans[i];
        require(span.begin <= span.end && span.end <= text.size(), "a span lies in the text");
        require(span.begin == span.end || !is_whitespace(text[span.begin]),
                "a span starts at its value, not at whitespace");
        if (i > 0) {
            require(spans[i - 1].end <= span.begin, "spans are in order and do not overlap");
            require(spans[i - 1].object < span.object, "one span per object, in object order");
        }
    }
    if (!plain.value) {
        return;
    }
    // A valid scene is strict JSON without duplicate keys, so nlohmann's reading of it is the
    // one the scan must agree with.
    const auto document = nlohmann::json::parse(text);
    const auto& objects = document.at("objects");
    for (const auto& span : spans) {
        require(span.object < objects.size(), "a span's object exists");
        require(nlohmann::json::parse(text.substr(span.begin, span.end - span.begin)) ==
                    objects.at(span.object).at("mesh"),
                "a span is exactly its object's mesh value");
    }
    if (text.find('\\') == std::string::npos) {
        std::size_t with_mesh = 0;
        for (const auto& o : objects) {
            with_mesh += o.contains("mesh") ? 1 : 0;
        }
        require(spans.size() == with_mesh, "every object's mesh is found");
    }
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view input(reinterpret_cast<const char*>(data), size);
    const auto split = input.find('\0');
    const std::string a = inflate(input.substr(0, split));
    const std::string b =
        split == std::string_view::npos ? std::string() : inflate(input.substr(split + 1));

    const protocol::limits defaults;
    protocol::mesh_cache meshes(64u << 20);
    const auto plain_a = protocol::parse_scene(a);
    check_spans(a, plain_a);
    require_same_result(plain_a, protocol::parse_scene(a, defaults, &meshes),
                        "A through an empty cache is A's plain parse");
    require_same_result(plain_a, protocol::parse_scene(a, defaults, &meshes),
                        "A through the cache it filled is A's plain parse");
    if (split == std::string_view::npos) {
        return 0;
    }
    const auto plain_b = protocol::parse_scene(b);
    check_spans(b, plain_b);
    require_same_result(plain_b, protocol::parse_scene(b, defaults, &meshes),
                        "B through A's cache is B's plain parse");
    protocol::limits triangles_only;
    triangles_only.max_face_vertices = 3;
    require_same_result(protocol::parse_scene(b, triangles_only),
                        protocol::parse_scene(b, triangles_only, &meshes),
                        "B under other limits through the cache is B's plain parse");
    return 0;
}
