#include "gl/egl_platform.hpp"
#include "gl_test_support.hpp"

#include <halfway/renderer/gl/gl_context.hpp>

#include <EGL/egl.h>
#include <gtest/gtest.h>

#include <array>
#include <barrier>
#include <cstdlib>
#include <iostream>
#include <string>
#include <thread>

namespace {

using halfway::renderer::backend_info;
using halfway::renderer::context_error;
using halfway::renderer::context_options;
using halfway::renderer::gl_context;
using halfway::test::gl_test;
using halfway::test::offscreen_target;
using halfway::test::rgba8;

bool contains(const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
}

void expect_filled(const backend_info& info) {
    EXPECT_TRUE(info.platform == "device" || info.platform == "surfaceless") << info.platform;
    EXPECT_FALSE(info.device.empty());
    EXPECT_FALSE(info.egl_vendor.empty());
    EXPECT_FALSE(info.egl_version.empty());
    EXPECT_FALSE(info.gl_vendor.empty());
    EXPECT_FALSE(info.gl_renderer.empty());
    EXPECT_FALSE(info.gl_version.empty());
    EXPECT_FALSE(info.glsl_version.empty());
    ASSERT_FALSE(info.attempts.empty());
    EXPECT_TRUE(contains(info.attempts.back(), ": ok")) << info.attempts.back();
}

// Throws the context_error of creating with `device`, or fails the test.
context_error create_error(const std::string& device) {
    try {
        gl_context::create(context_options{device});
    } catch (const context_error& error) {
        return error;
    }
    ADD_FAILURE() << "no context_error for device \"" << device << "\"";
    return context_error("none", {});
}

TEST(gl_context, creates_an_opengl_45_core_context_and_fills_the_info) {
    auto context = gl_context::create();
    expect_filled(context.info());
    EXPECT_TRUE(context.is_current());
    EXPECT_TRUE(context.usable());
    EXPECT_EQ(context.unusable_reason(), "");

    GLint major = 0;
    GLint minor = 0;
    GLint profile = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    glGetIntegerv(GL_MINOR_VERSION, &minor);
    glGetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
    EXPECT_TRUE(major > 4 || (major == 4 && minor >= 5)) << major << "." << minor;
    EXPECT_NE(profile & GL_CONTEXT_CORE_PROFILE_BIT, 0);
    EXPECT_TRUE(contains(context.info().gl_version, "Core Profile") ||
                !contains(context.info().gl_vendor, "Mesa"))
        << context.info().gl_version;
    EXPECT_EQ(halfway::renderer::drain_gl_errors(), std::nullopt);

    const auto& info = context.info();
    std::string attempts;
    for (const auto& attempt : info.attempts) {
        attempts += "\n  " + attempt;
    }
    RecordProperty("platform", info.platform);
    RecordProperty("gl_renderer", info.gl_renderer);
    std::cout << "platform: " << info.platform << "\ndevice: " << info.device
              << "\nEGL: " << info.egl_vendor << " " << info.egl_version
              << "\nGL: " << info.gl_vendor << " | " << info.gl_renderer << " | " << info.gl_version
              << " | GLSL " << info.glsl_version
              << "\nrobust access: " << (info.robust_access ? "yes" : "no")
              << "\nattempts:" << attempts << "\n";
}

// "auto" takes a hardware EGL device when there is one; on a machine whose only EGL device is
// Mesa's software one (EGL_MESA_device_software) it falls back to the surfaceless platform,
// and only without that to the software device.
TEST(gl_context, auto_prefers_hardware_then_surfaceless_then_software_devices) {
    const auto list = halfway::renderer::egl::enumerate_devices();
    bool any_hardware = false;
    for (const auto& d : list.devices) {
        any_hardware = any_hardware || d.hardware;
    }
    auto context = gl_context::create(context_options{"auto"});
    const auto& info = context.info();
    expect_filled(info);
    EXPECT_TRUE(contains(info.attempts.front(), "EGL device enumeration")) << info.attempts.front();
    if (!any_hardware && halfway::renderer::egl::client().platform_surfaceless) {
        EXPECT_EQ(info.platform, "surfaceless");
        EXPECT_TRUE(info.device.starts_with("Mesa surfaceless platform")) << info.device;
    } else if (any_hardware && info.platform == "device") {
        EXPECT_FALSE(contains(info.device, "EGL_MESA_device_software")) << info.device;
    }
}

TEST(gl_context, surfaceless_forces_the_mesa_surfaceless_platform) {
    if (!halfway::renderer::egl::client().platform_surfaceless) {
        GTEST_SKIP() << "no EGL_MESA_platform_surfaceless here";
    }
    auto context = gl_context::create(context_options{"surfaceless"});
    expect_filled(context.info());
    EXPECT_EQ(context.info().platform, "surfaceless");
    ASSERT_EQ(context.info().attempts.size(), 1u);
    EXPECT_TRUE(context.info().attempts[0].starts_with("Mesa surfaceless platform: ok"));
}

TEST(gl_context, an_explicit_index_selects_exactly_that_device) {
    const auto list = halfway::renderer::egl::enumerate_devices();
    if (list.devices.empty()) {
        GTEST_SKIP() << "no EGL devices: " << list.unavailable.value_or("none listed");
    }
    auto context = gl_context::create(context_options{"0"});
    expect_filled(context.info());
    EXPECT_EQ(context.info().platform, "device");
    EXPECT_TRUE(
        context.info().device.starts_with("EGL device 0 of " + std::to_string(list.devices.size())))
        << context.info().device;
}

TEST(gl_context, an_absent_device_index_throws_naming_the_attempts) {
    const auto error = create_error("99");
    const std::string message = error.what();
    EXPECT_TRUE(contains(message, "\"99\"")) << message;
    EXPECT_TRUE(contains(message, "EGL device 99: absent")) << message;
    ASSERT_FALSE(error.attempts().empty());
    for (const auto& attempt : error.attempts()) {
        EXPECT_TRUE(contains(message, attempt)) << attempt;
    }
}

TEST(gl_context, an_absent_drm_node_throws_naming_the_attempts) {
    const auto error = create_error("/dev/dri/nonexistent");
    const std::string message = error.what();
    EXPECT_TRUE(contains(message, "/dev/dri/nonexistent: no EGL device has this DRM node"))
        << message;
    for (const auto& attempt : error.attempts()) {
        EXPECT_TRUE(contains(message, attempt)) << attempt;
    }
    // Every enumerated device was looked at and named.
    const auto list = halfway::renderer::egl::enumerate_devices();
    EXPECT_EQ(error.attempts().size(), list.devices.size() + 2) << message;
}

TEST(gl_context, an_unrecognised_option_throws) {
    for (const auto* device : {"", "gpu", "-1", "0x1", "dev/dri/renderD128"}) {
        const auto error = create_error(device);
        EXPECT_TRUE(contains(error.what(), "is not auto, surfaceless")) << error.what();
    }
}

TEST(gl_context, options_come_from_halfway_egl_device) {
    const char* saved = std::getenv("HALFWAY_EGL_DEVICE");
    const std::string restore = saved != nullptr ? saved : "";
    ::unsetenv("HALFWAY_EGL_DEVICE");
    EXPECT_EQ(halfway::renderer::context_options_from_environment().device, "auto");
    ::setenv("HALFWAY_EGL_DEVICE", "", 1);
    EXPECT_EQ(halfway::renderer::context_options_from_environment().device, "auto");
    ::setenv("HALFWAY_EGL_DEVICE", "/dev/dri/renderD129", 1);
    EXPECT_EQ(halfway::renderer::context_options_from_environment().device, "/dev/dri/renderD129");
    if (saved != nullptr) {
        ::setenv("HALFWAY_EGL_DEVICE", restore.c_str(), 1);
    } else {
        ::unsetenv("HALFWAY_EGL_DEVICE");
    }
}

TEST(gl_context, a_failed_create_leaves_the_previous_context_current) {
    auto context = gl_context::create();
    ASSERT_TRUE(context.is_current());
    (void)create_error("99");
    EXPECT_TRUE(context.is_current());
}

// Two contexts in one process, alternately current on this thread: each keeps its own
// framebuffer (no sharing) and its own contents.
TEST(gl_context, two_contexts_alternate_on_one_thread) {
    auto first = gl_context::create();
    auto second = gl_context::create();
    EXPECT_TRUE(second.is_current());
    EXPECT_FALSE(first.is_current());

    {
        first.make_current();
        offscreen_target first_target;
        ASSERT_TRUE(first_target.complete());
        first_target.clear({1.0f, 0.0f, 0.0f, 1.0f});

        second.make_current();
        {
            offscreen_target second_target;
            ASSERT_TRUE(second_target.complete());
            second_target.clear({0.0f, 0.2f, 0.4f, 0.6f});

            first.make_current();
            EXPECT_TRUE(first_target.all({255, 0, 0, 255}));
            second.make_current();
            EXPECT_TRUE(second_target.all({0, 51, 102, 153}));
            EXPECT_EQ(halfway::renderer::drain_gl_errors(), std::nullopt);
        }
        first.make_current();
        EXPECT_TRUE(first_target.all({255, 0, 0, 255}));
        EXPECT_EQ(halfway::renderer::drain_gl_errors(), std::nullopt);
    }
    EXPECT_TRUE(first.check_health());
    EXPECT_TRUE(second.check_health());
}

// Two contexts on two threads at once, each clearing its framebuffer to its own colour and
// reading it back, in lock step so the GL work of both really interleaves.
TEST(gl_context, two_contexts_render_on_two_threads_at_once) {
    constexpr int rounds = 8;
    std::barrier sync(2);
    struct outcome {
        std::string error;
        int correct = 0;
        std::string platform;
    };
    outcome results[2];
    const std::array<float, 4> colours[2] = {{0.0f, 0.0f, 1.0f, 1.0f}, {0.2f, 1.0f, 0.0f, 0.4f}};
    const rgba8 expected[2] = {{0, 0, 255, 255}, {51, 255, 0, 102}};

    const auto work = [&](int which) {
        auto& result = results[which];
        bool dropped = false;
        try {
            auto context = gl_context::create();
            result.platform = context.info().platform;
            {
                offscreen_target target;
                sync.arrive_and_wait(); // both contexts exist now
                for (int round = 0; round < rounds; ++round) {
                    target.clear(colours[which]);
                    if (target.all(expected[which])) {
                        ++result.correct;
                    }
                    sync.arrive_and_wait();
                }
                if (const auto errors = halfway::renderer::drain_gl_errors()) {
                    result.error = *errors;
                }
            }
            dropped = true;
            sync.arrive_and_drop();
        } catch (const std::exception& e) {
            result.error = e.what();
        }
        if (!dropped) {
            sync.arrive_and_drop(); // never leave the other thread waiting
        }
    };
    std::thread a(work, 0);
    std::thread b(work, 1);
    a.join();
    b.join();
    for (const auto& result : results) {
        EXPECT_EQ(result.error, "");
        EXPECT_EQ(result.correct, rounds);
    }
}

// Contexts on one display share its initialization: destroying one must not end the display
// under the other (one eglTerminate would end it for every context of the process).
TEST(gl_context, contexts_on_one_display_count_references_to_it) {
    auto first = gl_context::create();
    const EGLDisplay display = eglGetCurrentDisplay();
    ASSERT_NE(display, EGL_NO_DISPLAY);
    EXPECT_EQ(halfway::renderer::egl::display_reference_count(display), 1u);
    {
        auto second = gl_context::create();
        ASSERT_EQ(eglGetCurrentDisplay(), display) << "the same options gave another display";
        EXPECT_EQ(halfway::renderer::egl::display_reference_count(display), 2u);
    }
    EXPECT_EQ(halfway::renderer::egl::display_reference_count(display), 1u);
    first.make_current();
    {
        offscreen_target target;
        target.clear({0.0f, 1.0f, 0.0f, 1.0f});
        EXPECT_TRUE(target.all({0, 255, 0, 255}));
    }
    EXPECT_EQ(halfway::renderer::drain_gl_errors(), std::nullopt);
    EXPECT_TRUE(first.check_health());
}

// The display outlives its last context (it stays initialized) and serves the next one.
TEST(gl_context, a_display_without_contexts_serves_the_next_one) {
    EGLDisplay display = EGL_NO_DISPLAY;
    {
        auto context = gl_context::create();
        display = eglGetCurrentDisplay();
    }
    EXPECT_EQ(eglGetCurrentContext(), EGL_NO_CONTEXT) << "destruction releases the context";
    EXPECT_EQ(halfway::renderer::egl::display_reference_count(display), 0u);
    EXPECT_NE(eglQueryString(display, EGL_VERSION), nullptr) << "still initialized";
    auto again = gl_context::create();
    EXPECT_EQ(eglGetCurrentDisplay(), display);
    EXPECT_EQ(halfway::renderer::egl::display_reference_count(display), 1u);
    offscreen_target target;
    target.clear({1.0f, 1.0f, 1.0f, 1.0f});
    EXPECT_TRUE(target.all({255, 255, 255, 255}));
}

TEST(gl_context, release_current_and_make_current) {
    auto context = gl_context::create();
    context.release_current();
    EXPECT_FALSE(context.is_current());
    EXPECT_EQ(eglGetCurrentContext(), EGL_NO_CONTEXT);
    context.release_current(); // not current: nothing to do
    context.make_current();
    EXPECT_TRUE(context.is_current());
    context.make_current(); // already current: a no-op
    EXPECT_TRUE(context.is_current());
}

TEST(gl_context, moving_keeps_the_context_and_empties_the_source) {
    auto context = gl_context::create();
    const auto renderer = context.info().gl_renderer;
    gl_context moved(std::move(context));
    EXPECT_TRUE(moved.usable());
    EXPECT_TRUE(moved.is_current());
    EXPECT_EQ(moved.info().gl_renderer, renderer);

    // NOLINTBEGIN(bugprone-use-after-move): the moved-from state is what is tested.
    EXPECT_FALSE(context.usable());
    EXPECT_FALSE(context.is_current());
    EXPECT_EQ(context.info().gl_renderer, "");
    EXPECT_EQ(context.unusable_reason(), "moved-from gl_context");
    EXPECT_FALSE(context.check_health());
    EXPECT_THROW(context.make_current(), context_error);
    context.release_current();
    // NOLINTEND(bugprone-use-after-move)

    auto other = gl_context::create();
    moved = std::move(other); // destroys the first context
    EXPECT_TRUE(moved.usable());
    moved.make_current();
    offscreen_target target;
    target.clear({0.0f, 0.0f, 0.0f, 0.0f});
    EXPECT_TRUE(target.all({0, 0, 0, 0}));
}

TEST(gl_context, context_error_copies_keep_the_attempts) {
    const context_error error("summary", {"one: failed", "two: failed"});
    const context_error copy = error; // NOLINT(performance-unnecessary-copy-initialization)
    EXPECT_STREQ(copy.what(), "summary; tried: [1] one: failed; [2] two: failed");
    ASSERT_EQ(copy.attempts().size(), 2u);
    EXPECT_EQ(copy.attempts()[1], "two: failed");
}

using gl_context_health = gl_test;

TEST_F(gl_context_health, a_fresh_context_is_healthy) {
    EXPECT_TRUE(context().check_health());
    EXPECT_TRUE(context().usable());
    EXPECT_EQ(context().unusable_reason(), "");
}

TEST_F(gl_context_health, mark_unusable_sticks_and_keeps_the_first_reason) {
    context().mark_unusable("GL_OUT_OF_MEMORY in job 7");
    EXPECT_FALSE(context().usable());
    EXPECT_FALSE(context().check_health());
    context().mark_unusable("a later consequence");
    EXPECT_EQ(context().unusable_reason(), "GL_OUT_OF_MEMORY in job 7");
    EXPECT_FALSE(context().check_health());
    EXPECT_FALSE(context().usable());
}

TEST_F(gl_context_health, an_empty_reason_still_marks_unusable) {
    context().mark_unusable("");
    EXPECT_FALSE(context().usable());
    EXPECT_EQ(context().unusable_reason(), "marked unusable");
}

TEST_F(gl_context_health, a_programming_error_is_drained_but_not_fatal) {
    glEnable(0xDEAD); // GL_INVALID_ENUM
    EXPECT_TRUE(context().check_health());
    EXPECT_EQ(halfway::renderer::drain_gl_errors(), std::nullopt);
}

// Mesa 22.3.6 answers a buffer over UINT32_MAX bytes with GL_OUT_OF_MEMORY without trying to
// allocate it (pipe_resource::width0 is 32 bits), so this is deterministic on llvmpipe; a
// driver that grants 1 TiB skips it.
TEST_F(gl_context_health, out_of_memory_marks_unusable_and_a_new_context_works) {
    {
        auto buffer = halfway::renderer::create_buffer();
        glNamedBufferData(buffer.id(), GLsizeiptr{1} << 40, nullptr, GL_STATIC_DRAW);
        const bool healthy = context().check_health();
        if (healthy) {
            GTEST_SKIP() << "this driver allocated a 1 TiB buffer";
        }
    }
    EXPECT_FALSE(context().usable());
    EXPECT_EQ(context().unusable_reason(), "GL_OUT_OF_MEMORY from glGetError");

    // The owner replaces it; the next job gets a healthy context.
    auto replacement = gl_context::create();
    EXPECT_TRUE(replacement.check_health());
    offscreen_target target;
    target.clear({1.0f, 0.0f, 1.0f, 1.0f});
    EXPECT_TRUE(target.all({255, 0, 255, 255}));
    EXPECT_EQ(halfway::renderer::drain_gl_errors(), std::nullopt);
}

} // namespace
