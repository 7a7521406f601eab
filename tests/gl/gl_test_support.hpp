#pragma once

// What the gl tier's tests share: a fixture with a current context, and a small offscreen
// colour target to clear and read back.

#include "gl/gl_check.hpp"
#include "gl/gl_handle.hpp"

#include <halfway/renderer/gl/gl_context.hpp>

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

namespace halfway::test {

// A context (per HALFWAY_EGL_DEVICE, "auto" by default) current for the whole test; every test
// ends with no GL error pending. Handles a test makes are locals of its body, so they are gone
// before TearDown and the context.
class gl_test : public ::testing::Test {
protected:
    void SetUp() override { context_.emplace(renderer::gl_context::create()); }
    void TearDown() override {
        if (context_ && context_->is_current()) {
            EXPECT_EQ(renderer::drain_gl_errors(), std::nullopt);
        }
    }
    renderer::gl_context& context() { return *context_; }

private:
    std::optional<renderer::gl_context> context_;
};

using rgba8 = std::array<std::uint8_t, 4>;

// A size x size RGBA8 renderbuffer behind a framebuffer, in the current context.
struct offscreen_target {
    static constexpr int size = 4;
    renderer::gl_framebuffer framebuffer = renderer::create_framebuffer();
    renderer::gl_renderbuffer colour = renderer::create_renderbuffer();

    offscreen_target() {
        glNamedRenderbufferStorage(colour.id(), GL_RGBA8, size, size);
        glNamedFramebufferRenderbuffer(framebuffer.id(), GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER,
                                       colour.id());
    }

    bool complete() const {
        return glCheckNamedFramebufferStatus(framebuffer.id(), GL_FRAMEBUFFER) ==
               GL_FRAMEBUFFER_COMPLETE;
    }

    void clear(const std::array<float, 4>& rgba) const {
        glClearNamedFramebufferfv(framebuffer.id(), GL_COLOR, 0, rgba.data());
    }

    // Every pixel, bottom row first.
    std::vector<rgba8> read() const {
        std::vector<rgba8> pixels(size * size);
        glNamedFramebufferReadBuffer(framebuffer.id(), GL_COLOR_ATTACHMENT0);
        glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer.id());
        glPixelStorei(GL_PACK_ALIGNMENT, 1);
        glReadPixels(0, 0, size, size, GL_RGBA, GL_UNSIGNED_BYTE, pixels.data());
        glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
        return pixels;
    }

    // Whether every pixel is `expected`. A clear to 0, 0.2, 0.4, 0.6, 1 converts to unorm8
    // exactly (0, 51, 102, 153, 255) on any conformant GL: no rasteriser tolerance needed.
    bool all(const rgba8& expected) const {
        for (const auto& pixel : read()) {
            if (pixel != expected) {
                return false;
            }
        }
        return true;
    }
};

} // namespace halfway::test
