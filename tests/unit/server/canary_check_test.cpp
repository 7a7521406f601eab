#include <halfway/server/ops/canary.hpp>

#include <gtest/gtest.h>

#include <cmath>

namespace halfway::server {
namespace {

// The canary's expected picture, written independently of check_canary: the square covers
// pixels 4..11 on both axes (x and y in [-0.5, 0.5] of an orthographic [-1, 1] view over 16
// pixels), lit with the closed-form colour (0.67, 0.59, 0.385), on the background (0, 0.5, 1).
renderer::image expected_canary() {
    renderer::image picture;
    picture.width = 16;
    picture.height = 16;
    picture.channels = 3;
    picture.samples_8bit.resize(picture.sample_count());
    const double lit[3] = {0.02 + 0.05 + 0.5 + 0.1, 0.04 + 0.1 + 0.25 + 0.2,
                           0.06 + 0.15 + 0.125 + 0.05};
    const double background[3] = {0, 0.5, 1};
    for (std::uint32_t y = 0; y < 16; ++y) {
        for (std::uint32_t x = 0; x < 16; ++x) {
            const bool covered = x >= 4 && x <= 11 && y >= 4 && y <= 11;
            for (int c = 0; c < 3; ++c) {
                picture.samples_8bit[(y * 16 + x) * 3 + static_cast<std::uint32_t>(c)] =
                    static_cast<std::uint8_t>(std::lround((covered ? lit : background)[c] * 255));
            }
        }
    }
    return picture;
}

TEST(CanaryCheck, TheExpectedPicturePasses) {
    EXPECT_EQ(check_canary(expected_canary()), "");
}

TEST(CanaryCheck, OneLevelOffStillPassesTwoDoNot) {
    auto picture = expected_canary();
    picture.samples_8bit[(8 * 16 + 8) * 3 + 1] += 1;
    EXPECT_EQ(check_canary(picture), "");
    picture.samples_8bit[(8 * 16 + 8) * 3 + 1] += 1;
    EXPECT_NE(check_canary(picture).find("lit pixel (8, 8) channel 1"), std::string::npos);
}

TEST(CanaryCheck, CatchesAWrongBackgroundAMissingSquareAndAWrongSize) {
    auto wrong_background = expected_canary();
    wrong_background.samples_8bit[2] = 0;
    EXPECT_NE(check_canary(wrong_background).find("background pixel (0, 0)"), std::string::npos);

    auto black = expected_canary();
    std::fill(black.samples_8bit.begin(), black.samples_8bit.end(), 0);
    EXPECT_NE(check_canary(black), "");

    auto small = expected_canary();
    small.width = 8;
    EXPECT_NE(check_canary(small), "");
}

} // namespace
} // namespace halfway::server
