#include "encoding/lossy_writer.hpp"

#include <memory>
#include <turbojpeg.h>
#include <webp/encode.h>

namespace halfway::renderer::lossy {

namespace {

struct tj_destroy {
    void operator()(void* handle) const { tjDestroy(handle); }
};

} // namespace

encoded encode_jpeg(const std::uint8_t* samples, std::uint32_t width, std::uint32_t height,
                    const jpeg_options& options) {
    encoded result;
    const std::unique_ptr<void, tj_destroy> handle(tjInitCompress());
    if (!handle) {
        result.error = std::string("TurboJPEG cannot start: ") + tjGetErrorStr2(nullptr);
        return result;
    }
    unsigned char* buffer = nullptr;
    unsigned long size = 0;
    const int flags = options.fast_dct ? TJFLAG_FASTDCT : TJFLAG_ACCURATEDCT;
    const int subsampling =
        options.subsampling == chroma_subsampling::half ? TJSAMP_420 : TJSAMP_444;
    const int status =
        tjCompress2(handle.get(), samples, static_cast<int>(width), 0, static_cast<int>(height),
                    TJPF_RGB, &buffer, &size, subsampling, options.quality, flags);
    if (status != 0) {
        result.error = std::string("JPEG encoding failed: ") + tjGetErrorStr2(handle.get());
    } else {
        result.bytes.assign(buffer, buffer + size);
    }
    tjFree(buffer);
    return result;
}

encoded encode_webp(const std::uint8_t* samples, std::uint32_t width, std::uint32_t height,
                    std::uint32_t channels, const webp_options& options) {
    encoded result;
    if (width > WEBP_MAX_DIMENSION || height > WEBP_MAX_DIMENSION) {
        result.error = "a WebP holds at most " + std::to_string(WEBP_MAX_DIMENSION) +
                       " pixels a side, and the image is " + std::to_string(width) + "x" +
                       std::to_string(height);
        return result;
    }
    WebPConfig config;
    if (!WebPConfigInit(&config)) {
        result.error = "libwebp's headers and library differ in version";
        return result;
    }
    config.quality = static_cast<float>(options.quality);
    config.method = options.method;
    config.lossless = options.lossless ? 1 : 0;
    config.exact = 1;
    if (!WebPValidateConfig(&config)) {
        result.error = "libwebp refuses quality " + std::to_string(options.quality) +
                       " with method " + std::to_string(options.method);
        return result;
    }
    WebPPicture picture;
    if (!WebPPictureInit(&picture)) {
        result.error = "libwebp's headers and library differ in version";
        return result;
    }
    picture.width = static_cast<int>(width);
    picture.height = static_cast<int>(height);
    picture.use_argb = options.lossless ? 1 : 0; // lossy codes YUV, lossless ARGB
    WebPMemoryWriter memory;
    WebPMemoryWriterInit(&memory);
    picture.writer = WebPMemoryWrite;
    picture.custom_ptr = &memory;
    const int stride = static_cast<int>(width * channels);
    const int imported = channels == 4 ? WebPPictureImportRGBA(&picture, samples, stride)
                                       : WebPPictureImportRGB(&picture, samples, stride);
    if (!imported) {
        result.error = "libwebp cannot take a " + std::to_string(width) + "x" +
                       std::to_string(height) + " picture";
    } else if (!WebPEncode(&config, &picture)) {
        result.error = "WebP encoding failed (libwebp error " +
                       std::to_string(static_cast<int>(picture.error_code)) + ")";
    } else {
        result.bytes.assign(memory.mem, memory.mem + memory.size);
    }
    WebPPictureFree(&picture);
    WebPMemoryWriterClear(&memory);
    return result;
}

} // namespace halfway::renderer::lossy
