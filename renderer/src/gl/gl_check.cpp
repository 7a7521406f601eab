#include "gl/gl_check.hpp"

#include <cstdio>
#include <cstdlib>

namespace halfway::renderer {

namespace {

// glGetError gives one code per kind and per call; a lost context may answer GL_CONTEXT_LOST
// for ever, so stop after more codes than there are kinds.
constexpr int max_drained = 16;

// Fatal errors gl_debug_check took off the current context of this thread. Per thread, as a
// context is used by one thread (gl_context.hpp); a thread that switches contexts between a
// debug check and the next drain would see them on the other context.
thread_local std::vector<GLenum> kept_fatal_errors;

std::vector<GLenum> read_gl_errors() {
    std::vector<GLenum> codes;
    for (int i = 0; i < max_drained; ++i) {
        const GLenum code = glGetError();
        if (code == GL_NO_ERROR) {
            break;
        }
        codes.push_back(code);
    }
    return codes;
}

} // namespace

std::string gl_error_name(GLenum code) {
    switch (code) {
    case GL_NO_ERROR:
        return "GL_NO_ERROR";
    case GL_INVALID_ENUM:
        return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE:
        return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION:
        return "GL_INVALID_OPERATION";
    case GL_INVALID_FRAMEBUFFER_OPERATION:
        return "GL_INVALID_FRAMEBUFFER_OPERATION";
    case GL_OUT_OF_MEMORY:
        return "GL_OUT_OF_MEMORY";
    case GL_STACK_OVERFLOW:
        return "GL_STACK_OVERFLOW";
    case GL_STACK_UNDERFLOW:
        return "GL_STACK_UNDERFLOW";
    case GL_CONTEXT_LOST:
        return "GL_CONTEXT_LOST";
    default:
        break;
    }
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "GL error 0x%04X", code);
    return buffer;
}

std::vector<GLenum> drain_gl_error_codes() {
    std::vector<GLenum> codes = std::move(kept_fatal_errors);
    kept_fatal_errors.clear();
    for (const GLenum code : read_gl_errors()) {
        codes.push_back(code);
    }
    return codes;
}

std::optional<std::string> drain_gl_errors() {
    const auto codes = drain_gl_error_codes();
    if (codes.empty()) {
        return std::nullopt;
    }
    std::string names;
    for (const GLenum code : codes) {
        if (!names.empty()) {
            names += ", ";
        }
        names += gl_error_name(code);
    }
    return names;
}

void gl_debug_check(const char* step, gl_call_site where) noexcept {
    std::string bugs;
    for (const GLenum code : read_gl_errors()) {
        if (is_fatal_gl_error(code)) {
            kept_fatal_errors.push_back(code);
            continue;
        }
        if (!bugs.empty()) {
            bugs += ", ";
        }
        bugs += gl_error_name(code);
    }
    if (bugs.empty()) {
        return;
    }
    std::fprintf(stderr, "halfway: %s after %s at %s:%u (%s)\n", bugs.c_str(), step, where.file,
                 where.line, where.function);
    std::abort();
}

} // namespace halfway::renderer
