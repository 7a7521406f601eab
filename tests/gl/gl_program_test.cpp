#include "gl/gl_program.hpp"
#include "gl_test_support.hpp"

#include <gtest/gtest.h>

#include <array>
#include <string>

namespace {

namespace renderer = halfway::renderer;
using gl_program_test = halfway::test::gl_test;

constexpr const char* vertex_source = R"(#version 450 core
layout(location = 0) in vec3 position;
out vec4 colour;
void main() {
    colour = vec4(position * 0.5 + 0.5, 1.0);
    gl_Position = vec4(position, 1.0);
}
)";

constexpr const char* fragment_source = R"(#version 450 core
in vec4 colour;
layout(location = 0) out vec4 fragment;
void main() { fragment = colour; }
)";

bool contains(const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
}

// The error of a build that must fail, or a failed test and an empty error.
renderer::program_error
expect_error(std::variant<renderer::gl_program, renderer::program_error> built) {
    if (auto* error = std::get_if<renderer::program_error>(&built)) {
        return std::move(*error);
    }
    ADD_FAILURE() << "the program built";
    return {};
}

TEST_F(gl_program_test, a_valid_program_links) {
    auto built = renderer::build_program(vertex_source, fragment_source);
    ASSERT_TRUE(std::holds_alternative<renderer::gl_program>(built))
        << std::get<renderer::program_error>(built).stage << ": "
        << std::get<renderer::program_error>(built).log;
    const auto& program = std::get<renderer::gl_program>(built);
    ASSERT_TRUE(program);
    GLint linked = GL_FALSE;
    GLint shaders = -1;
    glGetProgramiv(program.id(), GL_LINK_STATUS, &linked);
    glGetProgramiv(program.id(), GL_ATTACHED_SHADERS, &shaders);
    EXPECT_EQ(linked, GL_TRUE);
    EXPECT_EQ(shaders, 0) << "shaders stay detached after linking";
}

// The log names the line: Mesa writes "0:3(25): error: ...", NVIDIA "0(3) : error C1008: ...".
TEST_F(gl_program_test, a_broken_vertex_shader_returns_its_stage_and_log) {
    const auto error = expect_error(renderer::build_program(R"(#version 450 core
void main() {
    gl_Position = vec4(undefined_thing);
}
)",
                                                            fragment_source));
    EXPECT_EQ(error.stage, "vertex");
    EXPECT_FALSE(error.log.empty());
    EXPECT_TRUE(contains(error.log, "undefined_thing")) << error.log;
    EXPECT_TRUE(contains(error.log, "0:3(") || contains(error.log, "0(3)")) << error.log;
}

TEST_F(gl_program_test, a_broken_fragment_shader_returns_its_stage) {
    const auto error = expect_error(renderer::build_program(vertex_source, R"(#version 450 core
layout(location = 0) out vec4 fragment;
void main() { fragment = 1.0 +; }
)"));
    EXPECT_EQ(error.stage, "fragment");
    EXPECT_FALSE(error.log.empty());
}

TEST_F(gl_program_test, a_broken_geometry_shader_returns_its_stage) {
    const auto error = expect_error(renderer::build_program(renderer::program_sources{
        .vertex = vertex_source,
        .geometry = "#version 450 core\nlayout(points) in;\nvoid main() { EmitVertex( }\n",
        .fragment = fragment_source,
    }));
    EXPECT_EQ(error.stage, "geometry");
    EXPECT_FALSE(error.log.empty());
}

TEST_F(gl_program_test, mismatched_varyings_fail_to_link) {
    const auto error = expect_error(renderer::build_program(vertex_source, R"(#version 450 core
in vec3 colour;
layout(location = 0) out vec4 fragment;
void main() { fragment = vec4(colour, 1.0); }
)"));
    EXPECT_EQ(error.stage, "link");
    EXPECT_TRUE(contains(error.log, "colour")) << error.log;
}

TEST_F(gl_program_test, an_unknown_feedback_varying_fails_to_link) {
    const std::array<const char*, 1> varyings = {"no_such_output"};
    const auto error =
        expect_error(renderer::build_program(vertex_source, fragment_source, varyings));
    EXPECT_EQ(error.stage, "link");
    EXPECT_FALSE(error.log.empty());
}

TEST_F(gl_program_test, an_empty_vertex_source_is_an_error) {
    const auto error = expect_error(renderer::build_program("", fragment_source));
    EXPECT_EQ(error.stage, "vertex");
    EXPECT_FALSE(error.log.empty());
}

// The lead's colour tests capture per-vertex outputs this way: 3 points, rasteriser off, the
// captured vec4s read back from the buffer exactly (no rasterisation, no tolerance).
TEST_F(gl_program_test, transform_feedback_captures_a_varying) {
    constexpr const char* capture_source = R"(#version 450 core
out vec4 captured;
void main() {
    float i = float(gl_VertexID);
    captured = vec4(i, i * 0.5, 1.0 - i, 0.25);
    gl_Position = vec4(0.0, 0.0, 0.0, 1.0);
}
)";
    const std::array<const char*, 1> varyings = {"captured"};
    auto built = renderer::build_program(capture_source, "", varyings);
    ASSERT_TRUE(std::holds_alternative<renderer::gl_program>(built))
        << std::get<renderer::program_error>(built).log;
    const auto& program = std::get<renderer::gl_program>(built);

    constexpr int points = 3;
    std::array<float, 4 * points> captured{};
    auto buffer = renderer::create_buffer();
    glNamedBufferStorage(buffer.id(), sizeof captured, nullptr, GL_DYNAMIC_STORAGE_BIT);
    const auto vertex_array = renderer::create_vertex_array(); // core needs one bound to draw
    auto written = renderer::create_query(GL_TRANSFORM_FEEDBACK_PRIMITIVES_WRITTEN);
    // A surfaceless context has no default framebuffer (GL_FRAMEBUFFER_UNDEFINED), and a draw
    // needs a complete one even with the rasteriser discarding everything: Mesa 22.3.6 answers
    // GL_INVALID_FRAMEBUFFER_OPERATION otherwise. A framebuffer without attachments and with a
    // default size (GL 4.3) is complete and costs no memory.
    const auto framebuffer = renderer::create_framebuffer();
    glNamedFramebufferParameteri(framebuffer.id(), GL_FRAMEBUFFER_DEFAULT_WIDTH, 1);
    glNamedFramebufferParameteri(framebuffer.id(), GL_FRAMEBUFFER_DEFAULT_HEIGHT, 1);
    ASSERT_EQ(glCheckNamedFramebufferStatus(framebuffer.id(), GL_DRAW_FRAMEBUFFER),
              static_cast<GLenum>(GL_FRAMEBUFFER_COMPLETE));
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, framebuffer.id());

    glUseProgram(program.id());
    glBindVertexArray(vertex_array.id());
    glBindBufferBase(GL_TRANSFORM_FEEDBACK_BUFFER, 0, buffer.id());
    glEnable(GL_RASTERIZER_DISCARD);
    glBeginQuery(GL_TRANSFORM_FEEDBACK_PRIMITIVES_WRITTEN, written.id());
    glBeginTransformFeedback(GL_POINTS);
    glDrawArrays(GL_POINTS, 0, points);
    glEndTransformFeedback();
    glEndQuery(GL_TRANSFORM_FEEDBACK_PRIMITIVES_WRITTEN);
    glDisable(GL_RASTERIZER_DISCARD);
    glBindBufferBase(GL_TRANSFORM_FEEDBACK_BUFFER, 0, 0);
    glBindVertexArray(0);
    glUseProgram(0);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);

    GLuint primitives = 0;
    glGetQueryObjectuiv(written.id(), GL_QUERY_RESULT, &primitives);
    EXPECT_EQ(primitives, static_cast<GLuint>(points));
    glGetNamedBufferSubData(buffer.id(), 0, sizeof captured, captured.data());
    const std::array<float, 4 * points> expected = {
        0.0f, 0.0f, 1.0f, 0.25f, 1.0f, 0.5f, 0.0f, 0.25f, 2.0f, 1.0f, -1.0f, 0.25f,
    };
    EXPECT_EQ(captured, expected);
    EXPECT_EQ(renderer::drain_gl_errors(), std::nullopt);
}

} // namespace
