#include <halfway/renderer/encode.hpp>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <array>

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
};

const format_entry& entry(image_format format) {
    for (const auto& e : formats) {
        if (e.format == format) {
            return e;
        }
    }
    return formats.front();
}

// zlib level and one fixed row filter for each preset, chosen by bench/png_encode.cpp
// (docs/rendering.md has the table). libpng's adaptive choice (OpenImageIO's default, filter 0)
// tries every filter on every row: at level 1 it costs 4x the time of the "up" filter alone
// for a file 1% larger on the default scene.
struct png_setting {
    int level;
    int filter; // libpng PNG_FILTER_* bits: 16 sub, 32 up
};

png_setting png_setting_for(protocol::compression_preset preset) {
    switch (preset) {
    case protocol::compression_preset::fast:
        return {1, 32};
    case protocol::compression_preset::balanced:
        return {6, 16};
    case protocol::compression_preset::small:
        return {9, 16};
    }
    return {1, 32};
}

} // namespace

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

encoded_image encode(const image& picture, image_format format,
                     protocol::compression_preset compression) {
    encoded_image result;
    const format_entry& target = entry(format);
    OIIO::Filesystem::IOVecOutput memory(result.bytes);
    auto output = OIIO::ImageOutput::create(target.extension, &memory);
    if (!output) {
        result.error =
            "OpenImageIO has no writer for " + std::string(target.name) + ": " + OIIO::geterror();
        return result;
    }
    const OIIO::TypeDesc sample_type =
        picture.is_float() ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8;
    OIIO::ImageSpec spec(static_cast<int>(picture.width), static_cast<int>(picture.height),
                         static_cast<int>(picture.channels),
                         format == image_format::exr ? OIIO::TypeDesc::HALF
                                                     : OIIO::TypeDesc::UINT8);
    if (picture.channels == 4) {
        spec.alpha_channel = 3;
        // Our samples are straight alpha already; without this OpenImageIO would divide the
        // colour by alpha a second time on the way out (its PNG writer expects associated alpha).
        spec.attribute("oiio:UnassociatedAlpha", 1);
    }
    // The attribute holds a pointer to the proxy: its value is the address of that pointer.
    OIIO::Filesystem::IOProxy* proxy = &memory;
    spec.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    if (format == image_format::png) {
        const png_setting setting = png_setting_for(compression);
        spec.attribute("png:compressionLevel", setting.level);
        spec.attribute("png:filter", setting.filter);
    } else if (format == image_format::exr) {
        spec.attribute("compression",
                       compression == protocol::compression_preset::fast ? "zip" : "piz");
    } else {
        spec.attribute("compression", "zip");
    }
    // No timestamps or software tags: identical images must give identical bytes.
    if (!output->open(std::string(target.extension), spec)) {
        result.error =
            "cannot open the " + std::string(target.name) + " writer: " + output->geterror();
        return result;
    }
    const void* samples = picture.is_float()
                              ? static_cast<const void*>(picture.samples_float.data())
                              : static_cast<const void*>(picture.samples_8bit.data());
    if (!output->write_image(sample_type, samples) || !output->close()) {
        result.error = "writing " + std::string(target.name) + " failed: " + output->geterror();
        result.bytes.clear();
    }
    return result;
}

} // namespace halfway::renderer
