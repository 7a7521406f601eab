#pragma once

// glGetError, read out and named. Private to renderer/ (it includes the GL headers).
//
// GL keeps error flags per context; a call reads the flags of the calling thread's current
// context. Mesa 22.3.6 keeps one flag (the first error until it is read); other drivers keep
// one per error kind, so drain_gl_error_codes loops until GL_NO_ERROR.

// glvnd's libOpenGL exports every core GL function (4.5 included) for the current context's
// vendor, so the core-profile header with prototypes is all renderer/ needs: no loader library.
#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>

#include <optional>
#include <string>
#include <vector>

namespace halfway::renderer {

// "GL_INVALID_OPERATION", or "GL error 0x1234" for a code this header does not know.
std::string gl_error_name(GLenum code);

// Every pending error of the current context, oldest first, including the fatal ones
// (GL_OUT_OF_MEMORY, GL_CONTEXT_LOST) that gl_debug_check took off this thread earlier.
// Bounded: a lost context may report GL_CONTEXT_LOST on every call.
std::vector<GLenum> drain_gl_error_codes();

// The pending errors as "GL_INVALID_ENUM, GL_INVALID_OPERATION", or nullopt when there are none.
std::optional<std::string> drain_gl_errors();

// Whether an error means the context is unusable for good (not a bug of the caller).
constexpr bool is_fatal_gl_error(GLenum code) {
    return code == GL_OUT_OF_MEMORY || code == GL_CONTEXT_LOST;
}

// Drains the errors after a GL step. A programming error (GL_INVALID_*, GL_STACK_*, ...) prints
// the step, where it was and the error names on stderr and aborts, as assert does. Fatal
// errors are not the caller's bug: they are kept for this thread's next drain_gl_error_codes
// (so gl_context::check_health still sees them) and the step returns normally.
//
// The call site is taken the way std::source_location::current() takes it, through the
// compiler builtins g++ and clang share: clang 14 over libstdc++ 12 (the libFuzzer build of
// the HTTP fuzzer, which links the renderer) has no std::source_location.
struct gl_call_site {
    const char* file = "";
    unsigned line = 0;
    const char* function = "";

    static constexpr gl_call_site current(const char* file = __builtin_FILE(),
                                          unsigned line = __builtin_LINE(),
                                          const char* function = __builtin_FUNCTION()) noexcept {
        return {file, line, function};
    }
};
void gl_debug_check(const char* step, gl_call_site where = gl_call_site::current()) noexcept;

} // namespace halfway::renderer

// HALFWAY_GL_CHECK("glNamedBufferData") after a GL step: gl_debug_check in debug builds,
// nothing in release builds (glGetError can stall a GPU pipeline). Defining HALFWAY_GL_DEBUG to
// 1 or 0 forces it either way.
#ifndef HALFWAY_GL_DEBUG
#ifdef NDEBUG
#define HALFWAY_GL_DEBUG 0
#else
#define HALFWAY_GL_DEBUG 1
#endif
#endif

#if HALFWAY_GL_DEBUG
#define HALFWAY_GL_CHECK(step) ::halfway::renderer::gl_debug_check(step)
#else
#define HALFWAY_GL_CHECK(step) static_cast<void>(0)
#endif
