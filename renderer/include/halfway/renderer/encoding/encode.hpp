#pragma once

#include <halfway/protocol/scene.hpp>
#include <halfway/renderer/image.hpp>

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace halfway::renderer {

// The output formats. PNG is 8 bits per channel; EXR keeps unclamped float colour (half floats);
// TIFF is 8 bits; JPEG and WebP are 8-bit and lossy, their size set by a quality.
enum class image_format { png, exr, tiff, jpeg, webp };

// "png", "exr", "tiff", "jpeg", "webp"
std::optional<image_format> format_from_name(std::string_view name);
std::string_view media_type(image_format format); // "image/png", ...
std::string_view format_name(image_format format);
bool wants_float_samples(image_format format);
// Every format, in the order Accept negotiation prefers on a tie (png first).
std::span<const image_format> all_formats();

// Whether output.quality changes the format's bytes (JPEG, WebP).
bool is_lossy(image_format format);
// The quality a lossy format encodes with: output.quality, else the format's default (JPEG 90,
// WebP 80; chosen by measurement, docs/performance.md "JPEG and WebP"). nullopt for a lossless
// format, whatever output.quality says.
std::optional<std::uint32_t> effective_quality(image_format format,
                                               const protocol::output_options& output);

struct encoded_image {
    std::vector<unsigned char> bytes;
    std::string error; // empty on success
};

// Encodes into memory: 8-bit PNG with the project's PNG writer
// (renderer/src/encoding/png_writer.hpp; the preset picks its deflate engine, level and row
// filter), JPEG with libjpeg-turbo and WebP with libwebp (renderer/src/encoding/lossy_writer.hpp;
// at effective_quality), EXR, TIFF and float PNG through an OpenImageIO IOVecOutput proxy; no
// temporary file. JPEG has no alpha: a 4-channel picture is composited (straight alpha) onto
// `background`'s RGB. WebP keeps a 4-channel picture's straight alpha, as PNG does, unless it is
// 255 everywhere (libwebp then writes none). Pure CPU work, safe on any thread (the GL context is
// not involved). The same image and options give byte-identical output.
encoded_image encode(const image& picture, image_format format,
                     const protocol::output_options& output, const protocol::rgba& background);

// The above with output.quality absent and an opaque black background: for PNG, EXR and TIFF,
// which use neither.
encoded_image encode(const image& picture, image_format format,
                     protocol::compression_preset compression);

} // namespace halfway::renderer
