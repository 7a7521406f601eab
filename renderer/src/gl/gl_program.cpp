#include "gl/gl_program.hpp"

#include "gl/gl_check.hpp"

#include <limits>
#include <optional>
#include <vector>

namespace halfway::renderer {

namespace {

std::string shader_log(GLuint shader) {
    GLint length = 0;
    glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
    if (length <= 1) {
        return {};
    }
    std::string log(static_cast<std::size_t>(length), '\0');
    GLsizei written = 0;
    glGetShaderInfoLog(shader, length, &written, log.data());
    log.resize(static_cast<std::size_t>(written));
    return log;
}

std::string program_log(GLuint program) {
    GLint length = 0;
    glGetProgramiv(program, GL_INFO_LOG_LENGTH, &length);
    if (length <= 1) {
        return {};
    }
    std::string log(static_cast<std::size_t>(length), '\0');
    GLsizei written = 0;
    glGetProgramInfoLog(program, length, &written, log.data());
    log.resize(static_cast<std::size_t>(written));
    return log;
}

// The compiled shader, or the error of its stage.
std::variant<gl_shader, program_error> compile(GLenum type, const char* stage,
                                               std::string_view source) {
    if (source.size() > static_cast<std::size_t>(std::numeric_limits<GLint>::max())) {
        return program_error{stage, "source of " + std::to_string(source.size()) +
                                        " bytes is longer than GLint can say"};
    }
    auto shader = create_shader(type);
    if (!shader) {
        return program_error{stage, "glCreateShader failed (no current context?): " +
                                        drain_gl_errors().value_or("no GL error")};
    }
    const char* text = source.data();
    const auto length = static_cast<GLint>(source.size());
    glShaderSource(shader.id(), 1, &text, &length);
    glCompileShader(shader.id());
    HALFWAY_GL_CHECK("glCompileShader");
    GLint status = GL_FALSE;
    glGetShaderiv(shader.id(), GL_COMPILE_STATUS, &status);
    if (status != GL_TRUE) {
        auto log = shader_log(shader.id());
        return program_error{stage, log.empty() ? "compile failed with an empty info log" : log};
    }
    return shader;
}

} // namespace

std::variant<gl_program, program_error> build_program(const program_sources& sources) {
    struct stage_source {
        GLenum type;
        const char* name;
        std::string_view source;
    };
    const stage_source stages[] = {
        {GL_VERTEX_SHADER, "vertex", sources.vertex},
        {GL_GEOMETRY_SHADER, "geometry", sources.geometry},
        {GL_FRAGMENT_SHADER, "fragment", sources.fragment},
    };
    if (sources.vertex.empty()) {
        return program_error{"vertex", "no vertex shader source"};
    }
    std::vector<gl_shader> shaders;
    for (const auto& stage : stages) {
        if (stage.source.empty()) {
            continue;
        }
        auto compiled = compile(stage.type, stage.name, stage.source);
        if (auto* error = std::get_if<program_error>(&compiled)) {
            return std::move(*error);
        }
        shaders.push_back(std::get<gl_shader>(std::move(compiled)));
    }

    auto program = create_program();
    if (!program) {
        return program_error{"link", "glCreateProgram failed (no current context?): " +
                                         drain_gl_errors().value_or("no GL error")};
    }
    for (const auto& shader : shaders) {
        glAttachShader(program.id(), shader.id());
    }
    if (!sources.feedback_varyings.empty()) {
        if (sources.feedback_varyings.size() >
            static_cast<std::size_t>(std::numeric_limits<GLsizei>::max())) {
            return program_error{"link", "too many transform feedback varyings"};
        }
        glTransformFeedbackVaryings(program.id(),
                                    static_cast<GLsizei>(sources.feedback_varyings.size()),
                                    sources.feedback_varyings.data(), GL_INTERLEAVED_ATTRIBS);
        HALFWAY_GL_CHECK("glTransformFeedbackVaryings");
    }
    glLinkProgram(program.id());
    HALFWAY_GL_CHECK("glLinkProgram");
    // The linked program keeps what it needs; detached, the shaders are deleted with their
    // handles below instead of living as long as the program.
    for (const auto& shader : shaders) {
        glDetachShader(program.id(), shader.id());
    }
    GLint status = GL_FALSE;
    glGetProgramiv(program.id(), GL_LINK_STATUS, &status);
    if (status != GL_TRUE) {
        auto log = program_log(program.id());
        return program_error{"link", log.empty() ? "link failed with an empty info log" : log};
    }
    return program;
}

std::variant<gl_program, program_error> build_program(std::string_view vertex_source,
                                                      std::string_view fragment_source) {
    return build_program(program_sources{.vertex = vertex_source, .fragment = fragment_source});
}

std::variant<gl_program, program_error>
build_program(std::string_view vertex_source, std::string_view fragment_source,
              std::span<const char* const> feedback_varyings) {
    return build_program(program_sources{.vertex = vertex_source,
                                         .fragment = fragment_source,
                                         .feedback_varyings = feedback_varyings});
}

} // namespace halfway::renderer
