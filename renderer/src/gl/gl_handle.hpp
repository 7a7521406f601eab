#pragma once

// Move-only owners of GL object names (Magnum's and sokol's wrappers are the model): copy is
// deleted, a move leaves the source at id 0, the destructor deletes. One template, one small
// traits struct per object kind, and creation helpers with the GL 4.5 DSA glCreate* functions
// (which create the object at once, so glIs* is true from the start, unlike glGen*).
//
// Lifetime: a GL name belongs to the context that made it. Destroy (or reset) a handle on the
// thread of that context while it is current, before the context: a handle destroyed with
// another context current would delete that context's object of the same number. (No context
// shares objects with another here: gl_context creates each with EGL_NO_CONTEXT as share.)

#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>

#include <type_traits>
#include <utility>

namespace halfway::renderer {

template <typename Traits>
class gl_handle {
public:
    gl_handle() noexcept = default;
    // Takes ownership of `id` (0 for none).
    explicit gl_handle(GLuint id) noexcept : id_(id) {}
    ~gl_handle() { reset(); }

    gl_handle(const gl_handle&) = delete;
    gl_handle& operator=(const gl_handle&) = delete;
    gl_handle(gl_handle&& other) noexcept : id_(std::exchange(other.id_, 0)) {}
    gl_handle& operator=(gl_handle&& other) noexcept {
        if (this != &other) {
            reset();
            id_ = std::exchange(other.id_, 0);
        }
        return *this;
    }

    GLuint id() const noexcept { return id_; }
    explicit operator bool() const noexcept { return id_ != 0; }

    // Deletes the object (if any); the handle is then empty.
    void reset() noexcept {
        if (id_ != 0) {
            Traits::destroy(id_);
            id_ = 0;
        }
    }
    // Gives up ownership without deleting: the caller deletes the returned name.
    [[nodiscard]] GLuint release() noexcept { return std::exchange(id_, 0); }

private:
    GLuint id_ = 0;
};

namespace gl_traits {
struct buffer {
    static void destroy(GLuint id) noexcept { glDeleteBuffers(1, &id); }
};
struct vertex_array {
    static void destroy(GLuint id) noexcept { glDeleteVertexArrays(1, &id); }
};
struct framebuffer {
    static void destroy(GLuint id) noexcept { glDeleteFramebuffers(1, &id); }
};
struct renderbuffer {
    static void destroy(GLuint id) noexcept { glDeleteRenderbuffers(1, &id); }
};
struct texture {
    static void destroy(GLuint id) noexcept { glDeleteTextures(1, &id); }
};
struct shader {
    // An attached shader is only flagged for deletion; it goes when its program does.
    static void destroy(GLuint id) noexcept { glDeleteShader(id); }
};
struct program {
    static void destroy(GLuint id) noexcept { glDeleteProgram(id); }
};
struct query {
    static void destroy(GLuint id) noexcept { glDeleteQueries(1, &id); }
};
} // namespace gl_traits

using gl_buffer = gl_handle<gl_traits::buffer>;
using gl_vertex_array = gl_handle<gl_traits::vertex_array>;
using gl_framebuffer = gl_handle<gl_traits::framebuffer>;
using gl_renderbuffer = gl_handle<gl_traits::renderbuffer>;
using gl_texture = gl_handle<gl_traits::texture>;
using gl_shader = gl_handle<gl_traits::shader>;
using gl_program = gl_handle<gl_traits::program>;
using gl_query = gl_handle<gl_traits::query>;

static_assert(!std::is_copy_constructible_v<gl_buffer> && !std::is_copy_assignable_v<gl_buffer>);
static_assert(std::is_nothrow_move_constructible_v<gl_buffer> &&
              std::is_nothrow_move_assignable_v<gl_buffer>);

// Creation in the current context. An empty handle (id 0) means GL refused (no current
// context, or an invalid target: glGetError says which).
inline gl_buffer create_buffer() noexcept {
    GLuint id = 0;
    glCreateBuffers(1, &id);
    return gl_buffer(id);
}
inline gl_vertex_array create_vertex_array() noexcept {
    GLuint id = 0;
    glCreateVertexArrays(1, &id);
    return gl_vertex_array(id);
}
inline gl_framebuffer create_framebuffer() noexcept {
    GLuint id = 0;
    glCreateFramebuffers(1, &id);
    return gl_framebuffer(id);
}
inline gl_renderbuffer create_renderbuffer() noexcept {
    GLuint id = 0;
    glCreateRenderbuffers(1, &id);
    return gl_renderbuffer(id);
}
// target: GL_TEXTURE_2D, GL_TEXTURE_2D_MULTISAMPLE, ... (fixed for the texture's life).
inline gl_texture create_texture(GLenum target) noexcept {
    GLuint id = 0;
    glCreateTextures(target, 1, &id);
    return gl_texture(id);
}
// type: GL_VERTEX_SHADER, GL_GEOMETRY_SHADER, GL_FRAGMENT_SHADER, ...
inline gl_shader create_shader(GLenum type) noexcept {
    return gl_shader(glCreateShader(type));
}
inline gl_program create_program() noexcept {
    return gl_program(glCreateProgram());
}
// target: GL_SAMPLES_PASSED, GL_TIME_ELAPSED, GL_TRANSFORM_FEEDBACK_PRIMITIVES_WRITTEN, ...
inline gl_query create_query(GLenum target) noexcept {
    GLuint id = 0;
    glCreateQueries(target, 1, &id);
    return gl_query(id);
}

} // namespace halfway::renderer
