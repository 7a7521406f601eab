#include "encoding/lossy_writer.hpp"
#include "encoding/png_writer.hpp"

#include <halfway/renderer/encoding/encode.hpp>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <array>
#include <cmath>

namespace halfway::renderer {

namespace {

struct format_entry {
    image_format format;
    std::string_view name;
    std::string_view media_type;
    std::string_view extension; // tells OpenImageIO which writer to use
};

constexpr std::array formats{
    format_entry{image_format::png, "png", "image/png", "out.png"},
    format_entry{image_format::exr, "exr", "image/x-exr", "out.exr"},
    format_entry{image_format::tiff, "tiff", "image/tiff", "out.tif"},
    format_entry{image_format::jpeg, "jpeg", "image/jpeg", "out.jpg"},
    format_entry{image_format::webp, "webp", "image/webp", "out.webp"},
};

constexpr std::array format_order{image_format::png, image_format::exr, image_format::tiff,
                                  image_format::jpeg, image_format::webp};

// The lossy formats' defaults and settings, chosen by measurement (bench/png_encoders.cpp
// --lossy; docs/performance.md, "JPEG and WebP").
constexpr std::uint32_t default_jpeg_quality = 90;
constexpr std::uint32_t default_webp_quality = 80;
// - JPEG: libjpeg-turbo directly (OpenImageIO's writer is the same library with more work
//   around it). Chroma at every pixel from quality 90 up (as libvips does), halved below: on the
//   saturated edges of a lit sphere 4:2:0 leaves errors several times those of 4:4:4, which
//   is worth its extra bytes and time at the default quality.
// - WebP: libwebp's method 0, which is many times faster than the method 6 OpenImageIO's
//   writer asks for, for somewhat larger files; quality 80 is where fewer bytes start to cost
//   visibly more error.
constexpr std::uint32_t full_chroma_from_quality = 90;
constexpr int webp_method = 0;

const format_entry& entry(image_format format) {
    for (const auto& e : formats) {
        if (e.format == format) {
            return e;
        }
    }
    return formats.front();
}

// The PNG writer's engine, level and row filter for each preset, chosen by measurement
// (bench/png_encoders.cpp; docs/performance.md, "PNG encoder"):
// - fast (the default): the project's own encoder for rendered frames (pixel_run_deflate.hpp)
//   after the "up" filter: several times as fast as libpng with zlib level 1 for files of
//   about the same size, and faster than libdeflate's fastest level.
// - balanced: libdeflate level 6 after "sub": the size of zlib level 6 in less time.
// - small: zlib level 9 after "sub" (libdeflate 9 is faster but larger, libdeflate 12 smaller
//   but much slower).
png::options png_options_for(protocol::compression_preset preset) {
    switch (preset) {
    case protocol::compression_preset::fast:
        return {png::deflate_engine::pixel_runs, 0, png::row_filter::up};
    case protocol::compression_preset::balanced:
        return {png::deflate_engine::libdeflate, 6, png::row_filter::sub};
    case protocol::compression_preset::small:
        return {png::deflate_engine::zlib, 9, png::row_filter::sub};
    }
    return {png::deflate_engine::pixel_runs, 0, png::row_filter::up};
}

// One 8-bit channel value, rounded: round(clamp(c, 0, 1) * 255) as the renderer quantizes.
std::uint8_t to_8bit(double c) {
    return static_cast<std::uint8_t>(std::lround(std::clamp(c, 0.0, 1.0) * 255.0));
}

// RGBA in straight alpha over an opaque `background`: c a + b (1 - a), rounded.
std::vector<std::uint8_t> composite_rgb(const image& picture, const protocol::rgba& background) {
    const std::array<int, 3> under{to_8bit(background.r), to_8bit(background.g),
                                   to_8bit(background.b)};
    const std::size_t pixels = std::size_t{picture.width} * picture.height;
    std::vector<std::uint8_t> rgb(pixels * 3);
    for (std::size_t i = 0; i < pixels; ++i) {
        const std::uint8_t* in = &picture.samples_8bit[4 * i];
        const int a = in[3];
        for (std::size_t c = 0; c < 3; ++c) {
            rgb[3 * i + c] =
                static_cast<std::uint8_t>((in[c] * a + under[c] * (255 - a) + 127) / 255);
        }
    }
    return rgb;
}

encoded_image encode_lossy(const image& picture, image_format format, std::uint32_t quality,
                           const protocol::rgba& background) {
    encoded_image result;
    lossy::encoded out;
    if (format == image_format::jpeg) {
        const lossy::jpeg_options options{.quality = static_cast<int>(quality),
                                          .subsampling = quality >= full_chroma_from_quality
                                                             ? lossy::chroma_subsampling::full
                                                             : lossy::chroma_subsampling::half,
                                          .fast_dct = false};
        if (picture.channels == 4) {
            const auto rgb = composite_rgb(picture, background);
            out = lossy::encode_jpeg(rgb.data(), picture.width, picture.height, options);
        } else {
            out = lossy::encode_jpeg(picture.samples_8bit.data(), picture.width, picture.height,
                                     options);
        }
    } else {
        out = lossy::encode_webp(
            picture.samples_8bit.data(), picture.width, picture.height, picture.channels,
            {.quality = static_cast<int>(quality), .method = webp_method, .lossless = false});
    }
    result.bytes = std::move(out.bytes);
    result.error = std::move(out.error);
    return result;
}

} // namespace

std::span<const image_format> all_formats() {
    return format_order;
}

bool is_lossy(image_format format) {
    return format == image_format::jpeg || format == image_format::webp;
}

std::optional<std::uint32_t> effective_quality(image_format format,
                                               const protocol::output_options& output) {
    if (!is_lossy(format)) {
        return std::nullopt;
    }
    return output.quality.value_or(format == image_format::jpeg ? default_jpeg_quality
                                                                : default_webp_quality);
}

std::optional<image_format> format_from_name(std::string_view name) {
    for (const auto& e : formats) {
        if (e.name == name) {
            return e.format;
        }
    }
    return std::nullopt;
}

std::string_view media_type(image_format format) {
    return entry(format).media_type;
}
std::string_view format_name(image_format format) {
    return entry(format).name;
}
bool wants_float_samples(image_format format) {
    return format == image_format::exr;
}

namespace {

// EXR and TIFF through OpenImageIO's writers, into `result` (its bytes, or its error).
void encode_with_openimageio(const image& picture, image_format format,
                             protocol::compression_preset compression, encoded_image& result) {
    const format_entry& target = entry(format);
    OIIO::Filesystem::IOVecOutput memory(result.bytes);
    auto output = OIIO::ImageOutput::create(target.extension, &memory);
    if (!output) {
        result.error =
            "OpenImageIO has no writer for " + std::string(target.name) + ": " + OIIO::geterror();
        return;
    }
    const OIIO::TypeDesc sample_type =
        picture.is_float() ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8;
    OIIO::ImageSpec spec(static_cast<int>(picture.width), static_cast<int>(picture.height),
                         static_cast<int>(picture.channels),
                         format == image_format::exr ? OIIO::TypeDesc::HALF
                                                     : OIIO::TypeDesc::UINT8);
    if (picture.channels == 4) {
        spec.alpha_channel = 3;
        if (!picture.premultiplied_alpha) {
            // Straight samples: without this OpenImageIO would divide the colour by alpha a
            // second time on the way out (its PNG and TIFF writers expect associated alpha).
            spec.attribute("oiio:UnassociatedAlpha", 1);
        }
    }
    // The attribute holds a pointer to the proxy: its value is the address of that pointer.
    OIIO::Filesystem::IOProxy* proxy = &memory;
    spec.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    if (format == image_format::exr) {
        spec.attribute("compression",
                       compression == protocol::compression_preset::fast ? "zip" : "piz");
    } else {
        spec.attribute("compression", "zip");
    }
    // No timestamps or software tags: identical images must give identical bytes.
    if (!output->open(std::string(target.extension), spec)) {
        result.error =
            "cannot open the " + std::string(target.name) + " writer: " + output->geterror();
        return;
    }
    const void* samples = picture.is_float()
                              ? static_cast<const void*>(picture.samples_float.data())
                              : static_cast<const void*>(picture.samples_8bit.data());
    if (!output->write_image(sample_type, samples) || !output->close()) {
        result.error = "writing " + std::string(target.name) + " failed: " + output->geterror();
        result.bytes.clear();
    }
}

} // namespace

encoded_image encode(const image& picture, image_format format,
                     protocol::compression_preset compression) {
    return encode(picture, format,
                  protocol::output_options{.compression = compression, .quality = std::nullopt},
                  protocol::rgba{0, 0, 0, 1});
}

encoded_image encode(const image& picture, image_format format,
                     const protocol::output_options& settings, const protocol::rgba& background) {
    const protocol::compression_preset compression = settings.compression;
    encoded_image result;
    // EXR stores associated alpha; PNG, TIFF and WebP straight alpha (JPEG composites it). The
    // renderer makes each kind for its format (render_options::float_samples), so a mismatch is
    // a caller's error.
    const bool wants_premultiplied = format == image_format::exr && picture.channels == 4;
    if (picture.premultiplied_alpha != wants_premultiplied) {
        result.error = std::string(entry(format).name) + " needs " +
                       (wants_premultiplied ? "premultiplied" : "straight") +
                       " alpha, and the image holds " +
                       (picture.premultiplied_alpha ? "premultiplied" : "straight") + " alpha";
        return result;
    }
    if (is_lossy(format) && picture.is_float()) {
        result.error = std::string(entry(format).name) + " needs 8-bit samples";
        return result;
    }
    if ((format == image_format::png || is_lossy(format)) && !picture.is_float()) {
        if (picture.samples_8bit.size() != picture.sample_count()) {
            result.error = "the image holds " + std::to_string(picture.samples_8bit.size()) +
                           " samples, not width x height x channels = " +
                           std::to_string(picture.sample_count());
            return result;
        }
        if (is_lossy(format)) {
            return encode_lossy(picture, format, *effective_quality(format, settings), background);
        }
        auto png_file = png::encode(picture.samples_8bit.data(), picture.width, picture.height,
                                    picture.channels, png_options_for(compression));
        result.bytes = std::move(png_file.bytes);
        result.error = std::move(png_file.error);
        return result;
    }
    encode_with_openimageio(picture, format, compression, result);
    return result;
}

} // namespace halfway::renderer
