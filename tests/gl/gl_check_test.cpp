#include "gl/gl_check.hpp"
#include "gl_test_support.hpp"

#include <gtest/gtest.h>

namespace {

using halfway::renderer::drain_gl_error_codes;
using halfway::renderer::drain_gl_errors;
using halfway::renderer::gl_debug_check;
using halfway::renderer::gl_error_name;

using gl_check = halfway::test::gl_test;

TEST_F(gl_check, a_fresh_context_has_no_errors) {
    EXPECT_EQ(drain_gl_errors(), std::nullopt);
    EXPECT_TRUE(drain_gl_error_codes().empty());
}

TEST_F(gl_check, an_error_is_named_and_drained) {
    glEnable(0xDEAD);
    EXPECT_EQ(drain_gl_errors(), "GL_INVALID_ENUM");
    EXPECT_EQ(drain_gl_errors(), std::nullopt);

    GLuint missing = 0;
    glGenBuffers(-1, &missing);
    EXPECT_EQ(drain_gl_error_codes(), std::vector<GLenum>{GL_INVALID_VALUE});
}

TEST(gl_error_name, names_every_core_error) {
    EXPECT_EQ(gl_error_name(GL_NO_ERROR), "GL_NO_ERROR");
    EXPECT_EQ(gl_error_name(GL_INVALID_ENUM), "GL_INVALID_ENUM");
    EXPECT_EQ(gl_error_name(GL_INVALID_VALUE), "GL_INVALID_VALUE");
    EXPECT_EQ(gl_error_name(GL_INVALID_OPERATION), "GL_INVALID_OPERATION");
    EXPECT_EQ(gl_error_name(GL_INVALID_FRAMEBUFFER_OPERATION), "GL_INVALID_FRAMEBUFFER_OPERATION");
    EXPECT_EQ(gl_error_name(GL_OUT_OF_MEMORY), "GL_OUT_OF_MEMORY");
    EXPECT_EQ(gl_error_name(GL_STACK_OVERFLOW), "GL_STACK_OVERFLOW");
    EXPECT_EQ(gl_error_name(GL_STACK_UNDERFLOW), "GL_STACK_UNDERFLOW");
    EXPECT_EQ(gl_error_name(GL_CONTEXT_LOST), "GL_CONTEXT_LOST");
    EXPECT_EQ(gl_error_name(0x1234), "GL error 0x1234");
}

TEST_F(gl_check, the_debug_check_passes_a_clean_step) {
    glFlush();
    gl_debug_check("glFlush");
    EXPECT_EQ(drain_gl_errors(), std::nullopt);
}

TEST_F(gl_check, the_debug_check_aborts_on_a_programming_error) {
    GTEST_FLAG_SET(death_test_style, "threadsafe");
    EXPECT_DEATH(
        {
            glEnable(0xDEAD);
            gl_debug_check("glEnable(0xDEAD)");
        },
        "GL_INVALID_ENUM after glEnable\\(0xDEAD\\) at .*gl_check_test.cpp");
}

// Out-of-memory is not the caller's bug: the debug check keeps it for the next drain, where
// gl_context::check_health finds it. (See gl_context_test for why this OOM is deterministic on
// Mesa 22.3.6.)
TEST_F(gl_check, the_debug_check_keeps_fatal_errors_for_the_next_drain) {
    auto buffer = halfway::renderer::create_buffer();
    glNamedBufferData(buffer.id(), GLsizeiptr{1} << 40, nullptr, GL_STATIC_DRAW);
    gl_debug_check("glNamedBufferData(1 TiB)");
    const auto codes = drain_gl_error_codes();
    if (codes.empty()) {
        GTEST_SKIP() << "this driver allocated a 1 TiB buffer";
    }
    EXPECT_EQ(codes, std::vector<GLenum>{GL_OUT_OF_MEMORY});
    EXPECT_EQ(drain_gl_errors(), std::nullopt);
}

} // namespace
