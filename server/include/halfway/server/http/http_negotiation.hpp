#pragma once

// Header parsing that needs no socket: Content-Type, Accept, ETag, If-None-Match and
// Halfway-Deadline-Ms.

#include <halfway/renderer/encoding/encode.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace halfway::server {

// Whether a Content-Type value names application/json (parameters such as charset ignored).
bool is_json_media_type(std::string_view content_type);

// The output format an Accept value asks for: the supported type with the highest q, a more
// specific range winning ties (image/tiff over */*), then png, exr, tiff, jpeg, webp in that
// order. An absent or empty Accept is png. nullopt: nothing supported is acceptable (406).
std::optional<renderer::image_format> negotiate_format(std::string_view accept);

// Whether `accept` allows `format` (q > 0); an absent or empty Accept allows anything. For a
// stored result, whose format was chosen when the job was posted.
bool accepts(std::string_view accept, renderer::image_format format);

// The media types negotiate_format can choose, comma-separated: the 406's detail.
std::string supported_media_types();

// The strong entity tag of a render: the canonical scene hash, the output format with the
// quality a lossy one encodes with (renderer::effective_quality; the content hash leaves
// output.quality out, so that a PNG's tag does not depend on it), and the renderer version,
// quoted: "sha256:...;png;halfway-0.1.0", "sha256:...;jpeg-q90;halfway-0.1.0".
std::string make_etag(std::string_view content_hash, renderer::image_format format,
                      std::optional<std::uint32_t> quality, std::string_view renderer_version);

// Whether an If-None-Match value matches `etag` (weak comparison, as RFC 9110 13.1.2 asks:
// W/ prefixes are ignored; "*" matches anything).
bool if_none_match_matches(std::string_view if_none_match, std::string_view etag);

// A Halfway-Deadline-Ms value: a whole number of milliseconds from 1 to `limit`, digits only
// (no sign, no space). nullopt for anything else.
std::optional<std::uint32_t> parse_deadline_ms(std::string_view text, std::uint32_t limit);

} // namespace halfway::server
