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

// zlib level for each preset. PNG filters stay off (png:filter 0, OpenImageIO's default,
// which is libpng's PNG_NO_FILTERS... see docs/rendering.md for the measurement behind both).
int png_level(protocol::compression_preset preset) {
    switch (preset) {
    case protocol::compression_preset::fast:
        return 1;
    case protocol::compression_preset::balanced:
        return 6;
    case protocol::compression_preset::small:
        return 9;
    }
    return 1;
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
        spec.attribute("png:compressionLevel", png_level(compression));
        spec.attribute("png:filter", 0);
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
