#pragma once

#include <halfway/protocol/scene.hpp>
#include <halfway/renderer/image.hpp>

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace halfway::renderer {

// Output formats OpenImageIO writes well. PNG is 8 bits per channel; EXR keeps unclamped float
// colour (half floats); TIFF is 8 bits.
enum class image_format { png, exr, tiff };

std::optional<image_format> format_from_name(std::string_view name); // "png", "exr", "tiff"
std::string_view media_type(image_format format);                    // "image/png", ...
std::string_view format_name(image_format format);
bool wants_float_samples(image_format format);

struct encoded_image {
    std::vector<unsigned char> bytes;
    std::string error; // empty on success
};

// Encodes into memory: 8-bit PNG with the project's PNG writer (renderer/src/png_writer.hpp; the
// preset picks its deflate engine, level and row filter), EXR, TIFF and float PNG through an
// OpenImageIO IOVecOutput proxy; no temporary file. Pure CPU work, safe on any thread (the GL
// context is not involved). The same image and options give byte-identical output.
encoded_image encode(const image& picture, image_format format,
                     protocol::compression_preset compression);

} // namespace halfway::renderer
