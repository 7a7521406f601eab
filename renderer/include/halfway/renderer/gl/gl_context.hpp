#pragma once

// A headless desktop OpenGL 4.5 core context through EGL, with no window and no surface.
// This header includes neither EGL nor GL headers (pimpl), so code that only owns contexts,
// the server's workers for one, compiles without them.

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace halfway::renderer {

struct context_options {
    // Which EGL display to open:
    //   "auto"        the first hardware EGL device (EGL_EXT_platform_device) that gives a
    //                 hardware-accelerated 4.5 core context, then Mesa's surfaceless platform,
    //                 then the software EGL devices;
    //   "surfaceless" only Mesa's surfaceless platform (EGL_MESA_platform_surfaceless);
    //   "0", "1", ... exactly that EGL device, by its index in eglQueryDevicesEXT's list;
    //   "/dev/dri/…"  exactly the EGL device with that DRM node (render or primary).
    std::string device = "auto";
};

// context_options with `device` from the environment variable HALFWAY_EGL_DEVICE ("auto" when
// unset or empty).
context_options context_options_from_environment();

struct backend_info {
    std::string platform; // "device" (EGL_EXT_platform_device) or "surfaceless"
    // For people: "EGL device 1 of 2: /dev/dri/renderD128 (EGL_EXT_device_drm ...)", or
    // "Mesa surfaceless platform on EGL device 0 of 1: no DRM node (EGL_MESA_device_software)".
    std::string device;
    std::string egl_vendor;
    std::string egl_version;
    std::string gl_vendor;
    std::string gl_renderer;
    std::string gl_version;
    std::string glsl_version;
    // Whether the context has robust access with GL_LOSE_CONTEXT_ON_RESET (requested when the
    // display has EGL_EXT_create_context_robustness); without it a GPU reset is never reported.
    bool robust_access = false;
    // What was tried, in order, each with its outcome: "<what>: ok" or "<what>: <why not>".
    std::vector<std::string> attempts;
};

// gl_context::create found no display that gives a usable context, or the options are invalid.
// what() names every attempt and why it failed; attempts() has them one by one.
class context_error : public std::runtime_error {
public:
    context_error(const std::string& summary, std::vector<std::string> attempts);
    const std::vector<std::string>& attempts() const noexcept { return *attempts_; }

private:
    // Shared so that copying the exception cannot throw.
    std::shared_ptr<const std::vector<std::string>> attempts_;
};

// One EGL context on one display, current on no surface (EGL_KHR_surfaceless_context): render
// into framebuffer objects.
//
// Threading: a gl_context is owned and used by ONE thread. EGL binds a context to the thread
// that makes it current, and the GL calls of a thread go to its current context, so create it,
// make it current, render with it and destroy it on its owner thread. Several gl_contexts may
// live in one process, on one thread (make_current switches between them) or on several
// threads at once (each current on its own). It may move to another thread only while it is
// current on none (release_current on the old thread first).
//
// Lifetime: GL objects made in a context (the gl_handle wrappers) must be destroyed on its
// thread while it is current, before the gl_context itself.
//
// Health: GL_OUT_OF_MEMORY from glGetError, GL_CONTEXT_LOST, a non-zero
// glGetGraphicsResetStatus or a failed eglMakeCurrent marks the context unusable for good.
// Its owner must then destroy it and create another, so a failed job never poisons the next.
class gl_context {
public:
    // Opens a display per `options`, creates a desktop OpenGL 4.5 core context and makes it
    // current on the calling thread (replacing whatever context was current there). Throws
    // context_error naming every attempt when no display gives one.
    static gl_context create(const context_options& options = context_options_from_environment());

    // Destroys the context (after making no context current, if it is current on the calling
    // thread). Its display stays initialized for the next gl_context.
    ~gl_context();
    gl_context(gl_context&& other) noexcept;
    gl_context& operator=(gl_context&& other) noexcept;
    gl_context(const gl_context&) = delete;
    gl_context& operator=(const gl_context&) = delete;

    // Makes this context current on the calling thread (a no-op when it already is). Throws
    // context_error, and marks the context unusable, when EGL refuses.
    void make_current();
    // Makes no context current on the calling thread if this one is; never throws (a failure
    // marks the context unusable).
    void release_current() noexcept;
    // Whether this context is the calling thread's current context.
    bool is_current() const noexcept;

    // What create chose and how it got there. A moved-from gl_context has an empty one.
    const backend_info& info() const noexcept;

    // False once marked unusable (and for a moved-from gl_context).
    bool usable() const noexcept;
    // Marks the context unusable for good. The first reason is kept: it is the cause, later
    // ones are consequences.
    void mark_unusable(std::string reason);
    // Empty while usable.
    const std::string& unusable_reason() const noexcept;

    // Makes the context current, polls glGetGraphicsResetStatus and drains glGetError (errors
    // other than GL_OUT_OF_MEMORY and GL_CONTEXT_LOST are dropped: a job checks its own steps),
    // marking the context unusable on a reset, a loss or an out-of-memory; returns usable().
    // Call it between jobs.
    bool check_health() noexcept;

private:
    struct impl;
    explicit gl_context(std::unique_ptr<impl> state) noexcept;
    std::unique_ptr<impl> impl_;
};

} // namespace halfway::renderer
