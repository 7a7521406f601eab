#include <halfway/server/http/http_negotiation.hpp>

#include <gtest/gtest.h>

namespace halfway::server {
namespace {

using renderer::image_format;

TEST(Negotiation, PicksTheBestSupportedType) {
    EXPECT_EQ(negotiate_format(""), image_format::png);
    EXPECT_EQ(negotiate_format("*/*"), image_format::png);
    EXPECT_EQ(negotiate_format("image/tiff, */*;q=0.5"), image_format::tiff);
    EXPECT_EQ(negotiate_format("image/png;q=0.2, image/x-exr"), image_format::exr);
    EXPECT_EQ(negotiate_format("image/*, image/png;q=0"), image_format::exr);
    EXPECT_FALSE(negotiate_format("text/html"));
    EXPECT_FALSE(negotiate_format("image/png;q=0"));
}

TEST(Negotiation, OffersJpegAndWebpButNeverForAWildcard) {
    EXPECT_EQ(negotiate_format("image/jpeg"), image_format::jpeg);
    EXPECT_EQ(negotiate_format("image/webp"), image_format::webp);
    EXPECT_EQ(negotiate_format("image/webp, image/png;q=0.5"), image_format::webp);
    EXPECT_EQ(negotiate_format("image/jpeg, */*;q=0.1"), image_format::jpeg);
    // A browser's Accept: png keeps the ties, however many types are listed.
    EXPECT_EQ(negotiate_format("image/avif,image/webp,image/png,*/*;q=0.8"), image_format::png);
    EXPECT_EQ(negotiate_format("image/*"), image_format::png);
    EXPECT_FALSE(negotiate_format("image/gif"));
    EXPECT_TRUE(accepts("image/*", image_format::webp));
    EXPECT_FALSE(accepts("image/webp", image_format::jpeg));
    EXPECT_EQ(supported_media_types(),
              "image/png, image/x-exr, image/tiff, image/jpeg, image/webp");
}

TEST(Negotiation, EtagCarriesTheQualityOfALossyFormatOnly) {
    const std::string hash = "sha256:" + std::string(64, 'a');
    EXPECT_EQ(make_etag(hash, image_format::png, std::nullopt, "halfway-1"),
              "\"" + hash + ";png;halfway-1\"");
    EXPECT_EQ(make_etag(hash, image_format::jpeg, 90, "halfway-1"),
              "\"" + hash + ";jpeg-q90;halfway-1\"");
    EXPECT_NE(make_etag(hash, image_format::webp, 80, "halfway-1"),
              make_etag(hash, image_format::webp, 81, "halfway-1"));
}

TEST(Negotiation, AcceptsJudgesAStoredFormat) {
    EXPECT_TRUE(accepts("", image_format::tiff));
    EXPECT_TRUE(accepts("image/*", image_format::exr));
    EXPECT_TRUE(accepts("image/png, image/tiff;q=0.1", image_format::tiff));
    EXPECT_FALSE(accepts("image/png", image_format::tiff));
    EXPECT_FALSE(accepts("*/*, image/x-exr;q=0", image_format::exr));
    EXPECT_TRUE(accepts("*/*, image/x-exr;q=0", image_format::png));
    EXPECT_FALSE(accepts("text/plain", image_format::png));
}

TEST(Negotiation, DeadlineIsWholeMillisecondsWithinTheLimit) {
    EXPECT_EQ(parse_deadline_ms("1", 30000), 1U);
    EXPECT_EQ(parse_deadline_ms("30000", 30000), 30000U);
    EXPECT_FALSE(parse_deadline_ms("30001", 30000));
    EXPECT_FALSE(parse_deadline_ms("0", 30000));
    EXPECT_FALSE(parse_deadline_ms("", 30000));
    EXPECT_FALSE(parse_deadline_ms("-5", 30000));
    EXPECT_FALSE(parse_deadline_ms("+5", 30000));
    EXPECT_FALSE(parse_deadline_ms(" 5", 30000));
    EXPECT_FALSE(parse_deadline_ms("5 ", 30000));
    EXPECT_FALSE(parse_deadline_ms("5.0", 30000));
    EXPECT_FALSE(parse_deadline_ms("99999999999999999999999", 30000));
}

} // namespace
} // namespace halfway::server
