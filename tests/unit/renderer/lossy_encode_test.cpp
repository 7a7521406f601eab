// renderer::encode's JPEG and WebP (renderer/src/encoding/lossy_writer.hpp) decoded with
// OpenImageIO, an independent reader: the bytes are the format, the pixels are close to the source,
// the quality trades size as it says, and alpha follows docs/protocol.md (JPEG composited onto the
// background, WebP straight alpha wherever PNG has alpha). No GL.

#include <halfway/renderer/encoding/encode.hpp>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>
#include <webp/decode.h>

namespace {

namespace protocol = halfway::protocol;
namespace renderer = halfway::renderer;
using renderer::image_format;

constexpr std::uint32_t side = 256;

// Like S1 (the default scene): a Blinn-Phong-looking sphere, red-tinted diffuse with a white
// highlight, on a flat background; smooth shading with one hard, saturated silhouette. With
// `alpha`, 4 channels in straight alpha: the background's RGB at alpha 0 outside the disc, the
// disc at alpha 255 and a half-covered ring at its edge, as the renderer makes them.
renderer::image sphere_picture(bool alpha, const std::uint8_t background[3]) {
    renderer::image picture;
    picture.width = side;
    picture.height = side;
    picture.channels = alpha ? 4 : 3;
    picture.samples_8bit.resize(picture.sample_count());
    const double centre = side / 2.0, radius = side * 0.4;
    for (std::uint32_t y = 0; y < side; ++y) {
        for (std::uint32_t x = 0; x < side; ++x) {
            std::uint8_t* p = &picture.samples_8bit[(y * side + x) * picture.channels];
            const double dx = (x - centre) / radius, dy = (y - centre) / radius;
            const double r2 = dx * dx + dy * dy;
            if (r2 >= 1) {
                std::copy_n(background, 3, p);
                if (alpha) {
                    p[3] = 0;
                }
                continue;
            }
            const double nz = std::sqrt(1 - r2);
            const double diffuse = std::max(0.0, 0.5 * (-dx - dy) + 0.7 * nz);
            const double highlight = std::pow(std::max(0.0, 0.3 * (-dx - dy) + 0.9 * nz), 40);
            const double rgb[3] = {0.1 + 0.8 * diffuse + highlight,
                                   0.05 + 0.3 * diffuse + highlight,
                                   0.05 + 0.2 * diffuse + highlight};
            for (int c = 0; c < 3; ++c) {
                p[c] = static_cast<std::uint8_t>(std::lround(std::clamp(rgb[c], 0.0, 1.0) * 255));
            }
            if (alpha) {
                p[3] = r2 > 0.9 ? 128 : 255;
            }
        }
    }
    return picture;
}

struct decoded {
    std::uint32_t channels = 0;
    std::vector<std::uint8_t> samples;
};

decoded decode(const std::vector<unsigned char>& bytes, const char* name) {
    OIIO::Filesystem::IOMemReader memory(bytes.data(), bytes.size());
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    OIIO::Filesystem::IOProxy* proxy = &memory;
    config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    auto input = OIIO::ImageInput::open(name, &config);
    decoded out;
    if (!input) {
        ADD_FAILURE() << "OpenImageIO cannot open the " << name << ": " << OIIO::geterror();
        return out;
    }
    const auto& spec = input->spec();
    EXPECT_EQ(spec.width, int(side));
    EXPECT_EQ(spec.height, int(side));
    out.channels = std::uint32_t(spec.nchannels);
    out.samples.resize(std::size_t{side} * side * out.channels);
    EXPECT_TRUE(
        input->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, out.samples.data()))
        << input->geterror();
    return out;
}

// OpenImageIO 2.4's WebP reader associates alpha whatever oiio:UnassociatedAlpha asks, so the
// RGB under alpha 0 reads back as 0: straight alpha is checked with libwebp's own decoder.
decoded decode_webp_straight(const std::vector<unsigned char>& bytes) {
    int width = 0, height = 0;
    decoded out;
    std::uint8_t* rgba = WebPDecodeRGBA(bytes.data(), bytes.size(), &width, &height);
    if (rgba == nullptr) {
        ADD_FAILURE() << "libwebp cannot decode the WebP";
        return out;
    }
    EXPECT_EQ(width, int(side));
    EXPECT_EQ(height, int(side));
    out.channels = 4;
    out.samples.assign(rgba, rgba + std::size_t(width) * std::size_t(height) * 4);
    WebPFree(rgba);
    return out;
}

// The mean absolute difference per RGB sample (0..255).
double mean_rgb_error(const decoded& got, const std::vector<std::uint8_t>& want,
                      std::uint32_t want_channels) {
    double sum = 0;
    const std::size_t pixels = std::size_t{side} * side;
    for (std::size_t i = 0; i < pixels; ++i) {
        for (std::size_t c = 0; c < 3; ++c) {
            sum +=
                std::abs(int(got.samples[i * got.channels + c]) - int(want[i * want_channels + c]));
        }
    }
    return sum / double(pixels * 3);
}

const std::uint8_t grey_blue[3] = {51, 102, 204};
const protocol::rgba grey_blue_background{0.2, 0.4, 0.8, 1};

renderer::encoded_image encode(const renderer::image& picture, image_format format,
                               std::optional<std::uint32_t> quality = std::nullopt,
                               const protocol::rgba& background = grey_blue_background) {
    auto out =
        renderer::encode(picture, format,
                         protocol::output_options{.compression = protocol::compression_preset::fast,
                                                  .quality = quality},
                         background);
    EXPECT_EQ(out.error, "");
    return out;
}

TEST(LossyEncode, QualityIsTheScenesOrTheFormatsDefaultAndOnlyForLossyFormats) {
    const protocol::output_options absent{};
    const protocol::output_options given{.compression = protocol::compression_preset::fast,
                                         .quality = 42};
    EXPECT_EQ(renderer::effective_quality(image_format::jpeg, absent), 90U);
    EXPECT_EQ(renderer::effective_quality(image_format::webp, absent), 80U);
    EXPECT_EQ(renderer::effective_quality(image_format::webp, given), 42U);
    EXPECT_FALSE(renderer::effective_quality(image_format::png, given));
    EXPECT_FALSE(renderer::effective_quality(image_format::exr, given));
    EXPECT_EQ(renderer::format_from_name("jpeg"), image_format::jpeg);
    EXPECT_EQ(renderer::media_type(image_format::webp), "image/webp");
}

// The bound: at the defaults this picture reads back with a mean error of 0.85 (JPEG 90) and
// 1.7 (WebP 80) per sample, S1 to S4 with 0.2 to 0.7 (docs/performance.md, "JPEG and WebP"):
// this picture's small size and hard saturated silhouette make it harder than they are. 3 leaves
// room for other libjpeg-turbo and libwebp versions, while a channel order, row stride or colour
// conversion gone wrong moves samples by tens.
constexpr double mean_error_bound = 3.0;

TEST(LossyEncode, JpegIsAJpegCloseToTheSource) {
    const auto picture = sphere_picture(false, grey_blue);
    const auto out = encode(picture, image_format::jpeg);
    ASSERT_GE(out.bytes.size(), 3U);
    EXPECT_EQ(out.bytes[0], 0xFF);
    EXPECT_EQ(out.bytes[1], 0xD8);
    EXPECT_EQ(out.bytes[2], 0xFF);
    const auto back = decode(out.bytes, "in.jpg");
    ASSERT_EQ(back.channels, 3U);
    EXPECT_LT(mean_rgb_error(back, picture.samples_8bit, 3), mean_error_bound);
    EXPECT_EQ(encode(picture, image_format::jpeg).bytes, out.bytes) << "not deterministic";
}

TEST(LossyEncode, WebpIsAWebpCloseToTheSource) {
    const auto picture = sphere_picture(false, grey_blue);
    const auto out = encode(picture, image_format::webp);
    ASSERT_GE(out.bytes.size(), 12U);
    EXPECT_EQ(std::string(out.bytes.begin(), out.bytes.begin() + 4), "RIFF");
    EXPECT_EQ(std::string(out.bytes.begin() + 8, out.bytes.begin() + 12), "WEBP");
    const auto back = decode(out.bytes, "in.webp");
    ASSERT_EQ(back.channels, 3U) << "an opaque picture gets no alpha, as in PNG";
    EXPECT_LT(mean_rgb_error(back, picture.samples_8bit, 3), mean_error_bound);
    EXPECT_EQ(encode(picture, image_format::webp).bytes, out.bytes) << "not deterministic";
}

TEST(LossyEncode, HigherQualityIsLargerAndCloser) {
    const auto picture = sphere_picture(false, grey_blue);
    for (const auto& [format, name] :
         {std::pair{image_format::jpeg, "in.jpg"}, std::pair{image_format::webp, "in.webp"}}) {
        std::size_t last_size = 0;
        double last_error = 1e9;
        for (std::uint32_t q : {1U, 25U, 50U, 75U, 89U, 90U, 100U}) {
            const auto out = encode(picture, format, q);
            const double error = mean_rgb_error(decode(out.bytes, name), picture.samples_8bit, 3);
            EXPECT_GT(out.bytes.size(), last_size) << name << " quality " << q;
            EXPECT_LE(error, last_error + 0.05) << name << " quality " << q;
            last_size = out.bytes.size();
            last_error = error;
        }
    }
}

TEST(LossyEncode, JpegCompositesTranslucentPixelsOntoTheBackground) {
    const auto picture = sphere_picture(true, grey_blue);
    const auto back = decode(encode(picture, image_format::jpeg, 100).bytes, "in.jpg");
    ASSERT_EQ(back.channels, 3U);
    // c a + b (1 - a): the background where alpha is 0, the colour where 255, between on the
    // ring. Sampled in flat parts (a corner; the disc's centre; the ring's left) at quality 100.
    const auto at = [&](std::uint32_t x, std::uint32_t y, int c) {
        return int(back.samples[(y * side + x) * 3 + c]);
    };
    const auto source = [&](std::uint32_t x, std::uint32_t y, int c) {
        return int(picture.samples_8bit[(y * side + x) * 4 + c]);
    };
    for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(at(4, 4, c), grey_blue[c], 3) << c;
        EXPECT_NEAR(at(side / 2, side / 2, c), source(side / 2, side / 2, c), 3) << c;
        const std::uint32_t ring_x = std::uint32_t(side / 2 - side * 0.4 * 0.975);
        const int expected = (source(ring_x, side / 2, c) * 128 + grey_blue[c] * 127 + 127) / 255;
        EXPECT_NEAR(at(ring_x, side / 2, c), expected, 6) << c;
    }
    // Over another background the ring and the outside change, the disc does not.
    const auto black =
        decode(encode(picture, image_format::jpeg, 100, {0, 0, 0, 1}).bytes, "in.jpg");
    EXPECT_NEAR(int(black.samples[(4 * side + 4) * 3 + 2]), 0, 3);
}

TEST(LossyEncode, WebpKeepsStraightAlphaWherePngHasIt) {
    const auto picture = sphere_picture(true, grey_blue);
    const auto png = decode(encode(picture, image_format::png).bytes, "in.png");
    const auto webp_bytes = encode(picture, image_format::webp, 100).bytes;
    ASSERT_EQ(png.channels, 4U);
    ASSERT_EQ(decode(webp_bytes, "in.webp").channels, png.channels);
    const auto webp = decode_webp_straight(webp_bytes);
    const std::size_t pixels = std::size_t{side} * side;
    std::size_t alpha_differs = 0;
    for (std::size_t i = 0; i < pixels; ++i) {
        alpha_differs += webp.samples[4 * i + 3] != picture.samples_8bit[4 * i + 3];
    }
    EXPECT_EQ(alpha_differs, 0U) << "libwebp codes alpha losslessly at alpha_quality 100";
    // Straight alpha: under alpha 0 the background's own RGB stays (not black, not smeared).
    for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(int(webp.samples[(4 * side + 4) * 4 + c]), grey_blue[c], 3) << c;
    }
    EXPECT_LT(mean_rgb_error(webp, picture.samples_8bit, 4), mean_error_bound);
}

TEST(LossyEncode, RefusesWhatTheFormatCannotHold) {
    renderer::image wide;
    wide.width = 16384;
    wide.height = 1;
    wide.samples_8bit.resize(wide.sample_count());
    const auto too_wide = renderer::encode(wide, image_format::webp, {}, grey_blue_background);
    EXPECT_TRUE(too_wide.bytes.empty());
    EXPECT_NE(too_wide.error.find("16383"), std::string::npos) << too_wide.error;
    renderer::image floats;
    floats.width = floats.height = 2;
    floats.samples_float.resize(floats.sample_count());
    EXPECT_NE(renderer::encode(floats, image_format::jpeg, {}, grey_blue_background).error, "");
}

} // namespace
