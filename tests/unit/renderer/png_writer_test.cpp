// The PNG writer (renderer/src/encoding/png_writer.hpp) and renderer::encode's PNG: every engine,
// row filter and preset, over many images, decodes to exactly the source pixels with two decoders
// that share no code with the writer: tests/support's (zlib inflate, the chunk CRCs and the row
// filters undone from the PNG specification) and OpenImageIO's (libpng).

#include "encoding/png_writer.hpp"
#include "png_reference_decoder.hpp"

#include <halfway/renderer/encoding/encode.hpp>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <thread>
#include <vector>

#if defined(__SANITIZE_ADDRESS__)
#define HALFWAY_UNDER_ADDRESS_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define HALFWAY_UNDER_ADDRESS_SANITIZER 1
#endif
#endif

namespace {

#ifdef HALFWAY_UNDER_ADDRESS_SANITIZER
constexpr bool under_address_sanitizer = true;
#else
constexpr bool under_address_sanitizer = false;
#endif

namespace png = halfway::renderer::png;
namespace renderer = halfway::renderer;
using halfway::test_support::decode_png;

struct test_image {
    std::string name;
    std::uint32_t width, height, channels;
    std::vector<std::uint8_t> samples;
};

using pattern = std::uint8_t (*)(std::uint32_t x, std::uint32_t y, std::uint32_t c,
                                 std::mt19937& random);

test_image make(std::string name, std::uint32_t width, std::uint32_t height, std::uint32_t channels,
                pattern sample) {
    std::mt19937 random(width * 7919u + height * 31u + channels);
    test_image image{std::move(name) + " " + std::to_string(width) + "x" + std::to_string(height) +
                         "x" + std::to_string(channels),
                     width,
                     height,
                     channels,
                     {}};
    image.samples.reserve(std::size_t{width} * height * channels);
    for (std::uint32_t y = 0; y < height; ++y) {
        for (std::uint32_t x = 0; x < width; ++x) {
            for (std::uint32_t c = 0; c < channels; ++c) {
                image.samples.push_back(sample(x, y, c, random));
            }
        }
    }
    return image;
}

std::uint8_t noise(std::uint32_t, std::uint32_t, std::uint32_t, std::mt19937& random) {
    return static_cast<std::uint8_t>(random() >> 24);
}
std::uint8_t flat(std::uint32_t, std::uint32_t, std::uint32_t c, std::mt19937&) {
    return static_cast<std::uint8_t>(40 + 70 * c);
}
std::uint8_t horizontal_gradient(std::uint32_t x, std::uint32_t, std::uint32_t c, std::mt19937&) {
    return static_cast<std::uint8_t>(x * (c + 1));
}
std::uint8_t vertical_gradient(std::uint32_t, std::uint32_t y, std::uint32_t c, std::mt19937&) {
    return static_cast<std::uint8_t>(y / 3 + 50 * c);
}
// A shaded disc on a flat background, as a render looks: smooth inside, flat outside, a hard
// edge between, alpha 0 outside it.
std::uint8_t shaded_disc(std::uint32_t x, std::uint32_t y, std::uint32_t c, std::mt19937&) {
    const double dx = (double(x) - 200) / 180;
    const double dy = (double(y) - 150) / 130;
    const double r2 = dx * dx + dy * dy;
    if (r2 > 1) {
        return c == 3 ? 0 : static_cast<std::uint8_t>(20 * c);
    }
    const double shade = std::sqrt(1 - r2) * (0.5 + 0.5 * -dx);
    return c == 3 ? 255 : static_cast<std::uint8_t>(std::lround(255 * shade * (1 - 0.2 * c)));
}
// Dithering-like stripes: a period of two pixels, and long runs broken every 300 samples.
std::uint8_t stripes(std::uint32_t x, std::uint32_t y, std::uint32_t c, std::mt19937&) {
    return static_cast<std::uint8_t>(((x / 2 + y) % 2) * 200 + ((x * 3 + c) % 300 == 0) + c);
}

std::vector<test_image> images() {
    std::vector<test_image> all;
    for (const std::uint32_t channels : {1u, 2u, 3u, 4u}) {
        for (const auto& [w, h] : std::vector<std::pair<std::uint32_t, std::uint32_t>>{
                 {1, 1}, {2, 1}, {1, 7}, {3, 3}, {17, 5}, {255, 3}, {301, 64}}) {
            all.push_back(make("noise", w, h, channels, noise));
            all.push_back(make("flat", w, h, channels, flat));
            all.push_back(make("horizontal gradient", w, h, channels, horizontal_gradient));
            all.push_back(make("vertical gradient", w, h, channels, vertical_gradient));
            all.push_back(make("shaded disc", w, h, channels, shaded_disc));
            all.push_back(make("stripes", w, h, channels, stripes));
        }
    }
    return all;
}

// Large: many deflate blocks, matches across them, a row longer than a match.
std::vector<test_image> large_images() {
    return {make("shaded disc", 1023, 769, 3, shaded_disc),
            make("shaded disc", 1024, 512, 4, shaded_disc), make("noise", 700, 500, 3, noise),
            make("stripes", 2049, 300, 4, stripes), make("flat", 2048, 1024, 3, flat)};
}

std::vector<std::uint8_t> decode_with_openimageio(const std::vector<unsigned char>& file,
                                                  std::uint32_t channels) {
    OIIO::Filesystem::IOMemReader memory(file.data(), file.size());
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    OIIO::Filesystem::IOProxy* proxy = &memory;
    config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    auto input = OIIO::ImageInput::open("in.png", &config);
    if (!input) {
        ADD_FAILURE() << "OpenImageIO: " << OIIO::geterror();
        return {};
    }
    const OIIO::ImageSpec& spec = input->spec();
    EXPECT_EQ(std::uint32_t(spec.nchannels), channels);
    std::vector<std::uint8_t> pixels(std::size_t(spec.width) * spec.height * spec.nchannels);
    EXPECT_TRUE(input->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, pixels.data()))
        << input->geterror();
    return pixels;
}

// Both decoders give exactly the image; the chunks are IHDR, oFFs, IDAT..., IEND.
void expect_round_trip(const std::vector<unsigned char>& file, const test_image& image,
                       const std::string& what, bool with_openimageio = true) {
    SCOPED_TRACE(image.name + ", " + what);
    const auto decoded = decode_png(file);
    ASSERT_EQ(decoded.error, "");
    EXPECT_EQ(decoded.width, image.width);
    EXPECT_EQ(decoded.height, image.height);
    EXPECT_EQ(decoded.channels, image.channels);
    EXPECT_TRUE(decoded.samples == image.samples) << "the zlib decode differs";
    ASSERT_GE(decoded.chunk_types.size(), 4u);
    EXPECT_EQ(decoded.chunk_types[0], "IHDR");
    EXPECT_EQ(decoded.chunk_types[1], "oFFs") << "the offset chunk of the encoder before";
    for (std::size_t i = 2; i + 1 < decoded.chunk_types.size(); ++i) {
        EXPECT_EQ(decoded.chunk_types[i], "IDAT");
    }
    EXPECT_EQ(decoded.chunk_types.back(), "IEND");
    if (with_openimageio) {
        EXPECT_TRUE(decode_with_openimageio(file, image.channels) == image.samples)
            << "the OpenImageIO decode differs";
    }
}

std::vector<png::options> every_option() {
    std::vector<png::options> all;
    for (const auto filter :
         {png::row_filter::none, png::row_filter::sub, png::row_filter::up,
          png::row_filter::average, png::row_filter::paeth, png::row_filter::per_row}) {
        all.push_back({png::deflate_engine::pixel_runs, 0, filter});
        all.push_back({png::deflate_engine::libdeflate, 1, filter});
        all.push_back({png::deflate_engine::zlib, 1, filter, png::zlib_strategy::rle});
    }
    all.push_back({png::deflate_engine::libdeflate, 12, png::row_filter::up});
    all.push_back({png::deflate_engine::zlib, 9, png::row_filter::up});
    all.push_back({png::deflate_engine::zlib, 1, png::row_filter::up, png::zlib_strategy::fixed});
    return all;
}

std::string describe(const png::options& o) {
    return "engine " + std::to_string(int(o.engine)) + " level " + std::to_string(o.level) +
           " filter " + std::to_string(int(o.filter)) + " strategy " +
           std::to_string(int(o.strategy));
}

TEST(PngWriter, EveryEngineAndFilterDecodesToTheSourcePixels) {
    // Under AddressSanitizer, OpenImageIO's reader (uninstrumented, its every delete[] poisoned
    // by the sanitizer's allocator) made this test take 674 s on a busy two-core machine; there it
    // decodes one encoding in eight (eight is prime to the 21 options, so each of them is among
    // those decoded), while the zlib decode checks every option. The plain build decodes every
    // option with both.
    const auto options = every_option();
    std::size_t encoded = 0;
    for (const auto& image : images()) {
        for (const auto& o : options) {
            const auto out =
                png::encode(image.samples.data(), image.width, image.height, image.channels, o);
            ASSERT_EQ(out.error, "") << describe(o);
            expect_round_trip(out.bytes, image, describe(o),
                              !under_address_sanitizer || encoded++ % 8 == 0);
        }
    }
}

TEST(PngWriter, LargeImagesDecodeToTheSourcePixels) {
    for (const auto& image : large_images()) {
        for (const auto& o :
             {png::options{png::deflate_engine::pixel_runs, 0, png::row_filter::up},
              png::options{png::deflate_engine::pixel_runs, 0, png::row_filter::paeth},
              png::options{png::deflate_engine::libdeflate, 6, png::row_filter::sub}}) {
            const auto out =
                png::encode(image.samples.data(), image.width, image.height, image.channels, o);
            ASSERT_EQ(out.error, "");
            expect_round_trip(out.bytes, image, describe(o));
        }
    }
}

TEST(PngWriter, TheFiltersAreThoseOfThePngSpecification) {
    // 2 pixels x 2 rows, 1 channel: row 0 = 10 20, row 1 = 30 25.
    const std::vector<std::uint8_t> samples{10, 20, 30, 25};
    const auto filtered = [&](png::row_filter f) {
        return png::filter_rows(samples.data(), 2, 2, 1, f);
    };
    EXPECT_EQ(filtered(png::row_filter::none), (std::vector<std::uint8_t>{0, 10, 20, 0, 30, 25}));
    EXPECT_EQ(filtered(png::row_filter::sub), (std::vector<std::uint8_t>{1, 10, 10, 1, 30, 251}));
    EXPECT_EQ(filtered(png::row_filter::up), (std::vector<std::uint8_t>{2, 10, 20, 2, 20, 5}));
    // average: row 1: 30 - 10 / 2 = 25; 25 - (30 + 20) / 2 = 0
    EXPECT_EQ(filtered(png::row_filter::average), (std::vector<std::uint8_t>{3, 10, 15, 3, 25, 0}));
    // paeth: row 0 second: predictor(10, 0, 0) = 10 -> 10; row 1 first: predictor(0, 10, 0) = 10 ->
    // 20; second: p = 30 + 20 - 10 = 40, nearest is a = 30 -> 25 - 30 = 251
    EXPECT_EQ(filtered(png::row_filter::paeth), (std::vector<std::uint8_t>{4, 10, 10, 4, 20, 251}));
}

TEST(PngWriter, TheSamePixelsGiveTheSameBytesOnAnyThreadAfterAnyImage) {
    const auto small = make("shaded disc", 400, 300, 3, shaded_disc);
    const auto big = make("noise", 1500, 1200, 4, noise);
    const png::options fast{png::deflate_engine::pixel_runs, 0, png::row_filter::up};
    const auto encode_small = [&] {
        return png::encode(small.samples.data(), small.width, small.height, small.channels, fast)
            .bytes;
    };
    const auto first = encode_small();
    // The per-thread scratch memory now holds another image's data.
    ASSERT_EQ(png::encode(big.samples.data(), big.width, big.height, big.channels, fast).error, "");
    EXPECT_EQ(encode_small(), first);
    std::vector<unsigned char> elsewhere;
    std::thread([&] { elsewhere = encode_small(); }).join();
    EXPECT_EQ(elsewhere, first);
}

TEST(PngWriter, RefusesWhatPngCannotHold) {
    const std::vector<std::uint8_t> samples(64, 7);
    const png::options fast{};
    EXPECT_NE(png::encode(samples.data(), 2, 2, 5, fast).error, "");
    EXPECT_NE(png::encode(samples.data(), 2, 2, 0, fast).error, "");
    EXPECT_NE(png::encode(samples.data(), 0, 2, 3, fast).error, "");
    EXPECT_NE(png::encode(samples.data(), 2, 0, 3, fast).error, "");
    EXPECT_NE(png::encode(samples.data(), 2, 2, 3,
                          {png::deflate_engine::libdeflate, 13, png::row_filter::up})
                  .error,
              "");
    EXPECT_NE(
        png::encode(samples.data(), 2, 2, 3, {png::deflate_engine::zlib, 10, png::row_filter::up})
            .error,
        "");
}

// The product's entry point: every preset, RGB and RGBA (what the renderer gives).
TEST(Encode, EveryPresetWritesPngThatDecodesToTheSourcePixels) {
    std::vector<test_image> all;
    for (const std::uint32_t channels : {3u, 4u}) {
        all.push_back(make("shaded disc", 401, 301, channels, shaded_disc));
        all.push_back(make("noise", 33, 17, channels, noise));
        all.push_back(make("flat", 1, 1, channels, flat));
        all.push_back(make("stripes", 129, 65, channels, stripes));
    }
    for (const auto& image : all) {
        renderer::image picture;
        picture.width = image.width;
        picture.height = image.height;
        picture.channels = image.channels;
        picture.samples_8bit = image.samples;
        for (const auto preset : {halfway::protocol::compression_preset::fast,
                                  halfway::protocol::compression_preset::balanced,
                                  halfway::protocol::compression_preset::small}) {
            const auto encoded = renderer::encode(picture, renderer::image_format::png, preset);
            ASSERT_EQ(encoded.error, "");
            expect_round_trip(encoded.bytes, image, "preset " + std::to_string(int(preset)));
            EXPECT_EQ(encoded.bytes[25], image.channels == 4 ? 6 : 2) << "IHDR colour type";
        }
    }
}

TEST(Encode, RefusesAnImageWhoseSamplesDoNotMatchItsSize) {
    renderer::image picture;
    picture.width = 4;
    picture.height = 4;
    picture.channels = 3;
    picture.samples_8bit.assign(4 * 4 * 3 - 1, 0);
    const auto encoded = renderer::encode(picture, renderer::image_format::png,
                                          halfway::protocol::compression_preset::fast);
    EXPECT_NE(encoded.error, "");
    EXPECT_TRUE(encoded.bytes.empty());
}

} // namespace
