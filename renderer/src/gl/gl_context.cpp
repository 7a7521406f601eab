#include "gl/egl_platform.hpp"
#include "gl/gl_check.hpp"

#include <halfway/renderer/gl/gl_context.hpp>

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <utility>
#include <vector>

namespace halfway::renderer {

namespace {

// What context_options::device asks for.
struct request {
    enum class kind { automatic, surfaceless, index, path };
    kind what = kind::automatic;
    std::size_t index = 0;
    std::string path;
};

std::optional<request> parse_request(const std::string& device) {
    if (device == "auto") {
        return request{};
    }
    if (device == "surfaceless") {
        return request{request::kind::surfaceless, 0, {}};
    }
    if (!device.empty() && device.size() <= 9 &&
        device.find_first_not_of("0123456789") == std::string::npos) {
        return request{request::kind::index, std::stoul(device), {}};
    }
    if (!device.empty() && device.front() == '/') {
        return request{request::kind::path, 0, device};
    }
    return std::nullopt;
}

// One display to try.
struct candidate {
    const egl::device* device = nullptr; // null: Mesa's surfaceless platform
    // In "auto", a hardware device that only gives a software rasteriser is passed over: Mesa
    // opens a DRM node it has no GL driver for with kms_swrast (llvmpipe), which would hide a
    // working vendor device or surfaceless platform further down the list.
    bool reject_software_renderer = false;

    std::string label() const {
        return device != nullptr ? device->description() : "Mesa surfaceless platform";
    }
};

bool is_software_renderer(const std::string& renderer) {
    return renderer.starts_with("llvmpipe") || renderer.starts_with("softpipe") ||
           renderer.starts_with("swrast");
}

std::string gl_string(GLenum name) {
    const auto* value = glGetString(name);
    return value != nullptr ? reinterpret_cast<const char*>(value) : "";
}

std::string egl_string(EGLDisplay display, EGLint name) {
    const char* value = eglQueryString(display, name);
    return value != nullptr ? value : "";
}

// eglGetCurrentContext answers for the thread's bound API, which is OpenGL ES on every new
// thread: bind desktop GL first, or a current GL context reads as EGL_NO_CONTEXT.
EGLContext current_gl_context() noexcept {
    if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
        (void)eglGetError();
        return EGL_NO_CONTEXT;
    }
    return eglGetCurrentContext();
}

bool same_file(const std::string& a, const std::string& b) {
    if (a.empty() || b.empty()) {
        return false;
    }
    if (a == b) {
        return true;
    }
    // /dev/dri/by-path/... links name the same node.
    std::error_code ignored;
    const auto ca = std::filesystem::weakly_canonical(a, ignored);
    const auto cb = std::filesystem::weakly_canonical(b, ignored);
    return !ca.empty() && ca == cb;
}

std::string join_attempts(const std::vector<std::string>& attempts) {
    std::string text;
    for (std::size_t i = 0; i < attempts.size(); ++i) {
        text +=
            (i == 0 ? "" : "; ") + std::string("[") + std::to_string(i + 1) + "] " + attempts[i];
    }
    return text;
}

// The displays to try for `req`, in order; what was found or passed over goes to `attempts`.
// "auto" tries hardware devices first, then Mesa's surfaceless platform, then the software
// devices.
std::vector<candidate> candidates_for(const request& req, const std::string& device_option,
                                      const egl::device_list& list,
                                      std::vector<std::string>& attempts) {
    std::vector<candidate> candidates;
    const auto surfaceless = [&] {
        if (egl::client().platform_surfaceless) {
            candidates.push_back(candidate{});
        } else {
            attempts.push_back(
                "Mesa surfaceless platform: no EGL_MESA_platform_surfaceless in the client "
                "extensions");
        }
    };
    const auto enumeration = [&] {
        if (list.unavailable) {
            attempts.push_back("EGL device enumeration: " + *list.unavailable);
            return;
        }
        std::size_t hardware = 0;
        for (const auto& d : list.devices) {
            hardware += d.hardware ? 1 : 0;
        }
        attempts.push_back("EGL device enumeration: " + std::to_string(list.devices.size()) +
                           " device(s), " + std::to_string(hardware) + " hardware");
    };

    switch (req.what) {
    case request::kind::automatic:
        enumeration();
        for (const auto& d : list.devices) {
            if (d.hardware) {
                candidates.push_back(candidate{&d, true});
            }
        }
        surfaceless();
        for (const auto& d : list.devices) {
            if (!d.hardware) {
                candidates.push_back(candidate{&d, false});
            }
        }
        break;
    case request::kind::surfaceless:
        surfaceless();
        break;
    case request::kind::index:
        enumeration();
        if (req.index < list.devices.size()) {
            candidates.push_back(candidate{&list.devices[req.index], false});
        } else {
            attempts.push_back("EGL device " + device_option + ": absent (" +
                               std::to_string(list.devices.size()) + " device(s))");
        }
        break;
    case request::kind::path:
        enumeration();
        for (const auto& d : list.devices) {
            if (same_file(req.path, d.drm_render_node) || same_file(req.path, d.drm_primary_node)) {
                candidates.push_back(candidate{&d, false});
                break;
            }
            attempts.push_back(d.description() + ": not " + req.path);
        }
        if (candidates.empty()) {
            attempts.push_back(req.path + ": no EGL device has this DRM node");
        }
        break;
    }
    return candidates;
}

// The candidate's display, initialized, or a null reference with `why` set.
egl::display_ref open_display(const candidate& c, std::string& why) {
    const EGLDisplay raw =
        c.device != nullptr
            ? eglGetPlatformDisplay(EGL_PLATFORM_DEVICE_EXT, c.device->handle, nullptr)
            : eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (raw == EGL_NO_DISPLAY) {
        why = "eglGetPlatformDisplay failed: " + egl::last_error();
        return {};
    }
    return egl::display_ref::acquire(raw, why);
}

// Whether the display can give a desktop OpenGL core context with no surface, with OpenGL
// bound on this thread; else false with `why` set.
bool can_make_core_contexts(const egl::display_ref& display, std::string& why) {
    const auto& ext = display.extensions();
    const std::string version =
        std::to_string(display.major()) + "." + std::to_string(display.minor());
    if (!ext.opengl_api) {
        why = "EGL " + version + " display without OpenGL in EGL_CLIENT_APIS";
        return false;
    }
    if (!ext.create_context) {
        why = "EGL " + version + " without EGL_KHR_create_context: cannot ask for 4.5 core";
        return false;
    }
    if (!ext.surfaceless_context) {
        why = "no EGL_KHR_surfaceless_context (a context with no surface is all we make)";
        return false;
    }
    // eglBindAPI is per thread, and the default API of every thread is OpenGL ES: without this
    // call on the creating thread, eglCreateContext makes an ES context (or refuses the
    // desktop-GL profile attribute with EGL_BAD_ATTRIBUTE).
    if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
        why = "eglBindAPI(EGL_OPENGL_API) failed: " + egl::last_error();
        return false;
    }
    return true;
}

// The config a context is made with: none where EGL_KHR_no_config_context allows it, else any
// desktop-GL one that could have a pbuffer, since we never make a surface. Empty with `why`
// set when there is none.
std::optional<EGLConfig> choose_config(const egl::display_ref& display, std::string& why) {
    EGLConfig config = EGL_NO_CONFIG_KHR;
    if (display.extensions().no_config_context) {
        return config;
    }
    const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE,
                                        EGL_PBUFFER_BIT, EGL_NONE};
    EGLint found = 0;
    if (eglChooseConfig(display.get(), config_attributes, &config, 1, &found) != EGL_TRUE) {
        why = "eglChooseConfig failed: " + egl::last_error();
        return std::nullopt;
    }
    if (found < 1) {
        why = "eglChooseConfig found no desktop OpenGL config";
        return std::nullopt;
    }
    return config;
}

// A 4.5 core context, the debug bit off (EGL_CONTEXT_FLAGS_KHR has it). Robust access with
// LOSE_CONTEXT_ON_RESET where EGL_EXT_create_context_robustness says the driver has it, so
// glGetGraphicsResetStatus reports a GPU reset instead of rendering garbage; when the driver
// refuses that, a plain one, and `note` says why. These KHR names have the values of EGL 1.5's
// core attributes. EGL_NO_CONTEXT when both fail (egl::last_error() says why).
EGLContext create_core_context(const egl::display_ref& display, EGLConfig config,
                               std::string& note) {
    const auto create = [&](bool robust) {
        std::vector<EGLint> attributes = {
            EGL_CONTEXT_MAJOR_VERSION_KHR,
            4,
            EGL_CONTEXT_MINOR_VERSION_KHR,
            5,
            EGL_CONTEXT_OPENGL_PROFILE_MASK_KHR,
            EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT_KHR,
            EGL_CONTEXT_FLAGS_KHR,
            robust ? EGL_CONTEXT_OPENGL_ROBUST_ACCESS_BIT_KHR : 0,
        };
        if (robust) {
            attributes.insert(attributes.end(), {EGL_CONTEXT_OPENGL_RESET_NOTIFICATION_STRATEGY_KHR,
                                                 EGL_LOSE_CONTEXT_ON_RESET_KHR});
        }
        attributes.push_back(EGL_NONE);
        // No share context: objects of one gl_context are never visible in another.
        return eglCreateContext(display.get(), config, EGL_NO_CONTEXT, attributes.data());
    };
    EGLContext context = EGL_NO_CONTEXT;
    if (display.extensions().create_context_robustness) {
        context = create(true);
        if (context == EGL_NO_CONTEXT) {
            note = " (robust access refused: " + egl::last_error() + ")";
        }
    }
    if (context == EGL_NO_CONTEXT) {
        context = create(false);
    }
    return context;
}

// What the context current on this thread is, into `info`, and whether it is one we take: 4.5
// or later, core, no GL error, and not a software rasteriser where the candidate refuses one.
bool describe_current_context(EGLDisplay display, const candidate& c, backend_info& info,
                              std::string& why) {
    info.egl_vendor = egl_string(display, EGL_VENDOR);
    info.egl_version = egl_string(display, EGL_VERSION);
    info.gl_vendor = gl_string(GL_VENDOR);
    info.gl_renderer = gl_string(GL_RENDERER);
    info.gl_version = gl_string(GL_VERSION);
    info.glsl_version = gl_string(GL_SHADING_LANGUAGE_VERSION);
    GLint major = 0;
    GLint minor = 0;
    GLint profile = 0;
    GLint flags = 0;
    GLint strategy = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    glGetIntegerv(GL_MINOR_VERSION, &minor);
    glGetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
    glGetIntegerv(GL_CONTEXT_FLAGS, &flags);
    glGetIntegerv(GL_RESET_NOTIFICATION_STRATEGY, &strategy);
    info.robust_access =
        (flags & GL_CONTEXT_FLAG_ROBUST_ACCESS_BIT) != 0 && strategy == GL_LOSE_CONTEXT_ON_RESET;
    const auto errors = drain_gl_errors();
    if (major < 4 || (major == 4 && minor < 5)) {
        why = "got OpenGL " + std::to_string(major) + "." + std::to_string(minor) + " (" +
              info.gl_version + "), below 4.5";
        return false;
    }
    if ((profile & GL_CONTEXT_CORE_PROFILE_BIT) == 0) {
        why = "got a context without the core profile bit (" + info.gl_version + ")";
        return false;
    }
    if (errors) {
        why = "GL errors while querying a new context: " + *errors;
        return false;
    }
    if (c.reject_software_renderer && is_software_renderer(info.gl_renderer)) {
        why = "only a software rasteriser (" + info.gl_renderer + ") on a hardware device";
        return false;
    }
    if (c.device != nullptr) {
        info.platform = "device";
        info.device = c.device->description();
    } else {
        info.platform = "surfaceless";
        info.device = "Mesa surfaceless platform";
        if (const auto on = egl::display_device_description(display); !on.empty()) {
            info.device += " on " + on;
        }
    }
    return true;
}

} // namespace

context_error::context_error(const std::string& summary, std::vector<std::string> attempts)
    : std::runtime_error(attempts.empty() ? summary
                                          : summary + "; tried: " + join_attempts(attempts)),
      attempts_(std::make_shared<const std::vector<std::string>>(std::move(attempts))) {}

context_options context_options_from_environment() {
    context_options options;
    if (const char* device = std::getenv("HALFWAY_EGL_DEVICE");
        device != nullptr && *device != '\0') {
        options.device = device;
    }
    return options;
}

struct gl_context::impl {
    egl::display_ref display;
    EGLContext context = EGL_NO_CONTEXT;
    backend_info info;
    std::string unusable_reason;

    impl() = default;
    impl(const impl&) = delete;
    impl& operator=(const impl&) = delete;

    // Reverse order of creation: not current, context, display reference (which leaves the
    // display initialized for the next context: egl_platform.hpp says why).
    ~impl() {
        if (context != EGL_NO_CONTEXT) {
            if (current_gl_context() == context) {
                (void)eglMakeCurrent(display.get(), EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
            }
            // Current on another thread (against the rules of gl_context.hpp), EGL defers the
            // destruction until it is released there.
            if (eglDestroyContext(display.get(), context) != EGL_TRUE) {
                (void)eglGetError();
            }
        }
        display.reset();
    }

    // Creates and checks a context on one display. Returns it current on this thread (with
    // `why` holding a note for the outcome, usually empty), or null with `why` set and nothing
    // of it left (context destroyed, display reference dropped).
    static std::unique_ptr<impl> open(const candidate& c, std::string& why);
};

gl_context::gl_context(std::unique_ptr<impl> state) noexcept : impl_(std::move(state)) {}
gl_context::~gl_context() = default;
gl_context::gl_context(gl_context&& other) noexcept = default;
gl_context& gl_context::operator=(gl_context&& other) noexcept = default;

gl_context gl_context::create(const context_options& options) {
    const auto req = parse_request(options.device);
    if (!req) {
        throw context_error("halfway: EGL device option \"" + options.device +
                                "\" is not auto, surfaceless, a device index or a /dev path",
                            {});
    }
    std::vector<std::string> attempts;
    const auto list =
        req->what == request::kind::surfaceless ? egl::device_list{} : egl::enumerate_devices();
    const std::vector<candidate> candidates = candidates_for(*req, options.device, list, attempts);

    // A failed create leaves the thread's previous context current again.
    const EGLDisplay previous_display = eglGetCurrentDisplay();
    const EGLContext previous_context = current_gl_context();
    const EGLSurface previous_draw = eglGetCurrentSurface(EGL_DRAW);
    const EGLSurface previous_read = eglGetCurrentSurface(EGL_READ);

    for (const auto& c : candidates) {
        std::string why;
        auto state = impl::open(c, why);
        if (state) {
            attempts.push_back(c.label() + ": ok" + why);
            state->info.attempts = std::move(attempts);
            return gl_context(std::move(state));
        }
        attempts.push_back(c.label() + ": " + why);
    }

    if (previous_context != EGL_NO_CONTEXT) {
        (void)eglMakeCurrent(previous_display, previous_draw, previous_read, previous_context);
    }
    throw context_error("halfway: no EGL display gave an OpenGL 4.5 core context (device \"" +
                            options.device + "\")",
                        std::move(attempts));
}

std::unique_ptr<gl_context::impl> gl_context::impl::open(const candidate& c, std::string& why) {
    auto state = std::make_unique<impl>();
    state->display = open_display(c, why);
    if (!state->display || !can_make_core_contexts(state->display, why)) {
        return nullptr;
    }
    const EGLDisplay display = state->display.get();
    const auto config = choose_config(state->display, why);
    if (!config) {
        return nullptr;
    }
    std::string note;
    state->context = create_core_context(state->display, *config, note);
    if (state->context == EGL_NO_CONTEXT) {
        why = "eglCreateContext(OpenGL 4.5 core) failed: " + egl::last_error() + note;
        return nullptr;
    }
    if (eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, state->context) != EGL_TRUE) {
        why = "eglMakeCurrent(EGL_NO_SURFACE) failed: " + egl::last_error();
        return nullptr;
    }
    if (!describe_current_context(display, c, state->info, why)) {
        return nullptr;
    }
    why = note; // on success, what the outcome "ok" should add
    return state;
}

void gl_context::make_current() {
    if (!impl_) {
        throw context_error("halfway: make_current on a moved-from gl_context", {});
    }
    if (current_gl_context() == impl_->context) {
        return;
    }
    if (eglMakeCurrent(impl_->display.get(), EGL_NO_SURFACE, EGL_NO_SURFACE, impl_->context) !=
        EGL_TRUE) {
        const auto reason = "eglMakeCurrent failed: " + egl::last_error();
        mark_unusable(reason);
        throw context_error("halfway: " + reason, {});
    }
}

void gl_context::release_current() noexcept {
    if (!impl_ || current_gl_context() != impl_->context) {
        return;
    }
    if (eglMakeCurrent(impl_->display.get(), EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT) !=
        EGL_TRUE) {
        try {
            mark_unusable("eglMakeCurrent(EGL_NO_CONTEXT) failed: " + egl::last_error());
        } catch (...) {
            // Out of memory for the reason: the context stays usable on paper; nothing better.
        }
    }
}

bool gl_context::is_current() const noexcept {
    return impl_ && current_gl_context() == impl_->context;
}

const backend_info& gl_context::info() const noexcept {
    static const backend_info none;
    return impl_ ? impl_->info : none;
}

bool gl_context::usable() const noexcept {
    return impl_ && impl_->unusable_reason.empty();
}

void gl_context::mark_unusable(std::string reason) {
    if (impl_ && impl_->unusable_reason.empty()) {
        impl_->unusable_reason = reason.empty() ? "marked unusable" : std::move(reason);
    }
}

const std::string& gl_context::unusable_reason() const noexcept {
    static const std::string moved_from = "moved-from gl_context";
    return impl_ ? impl_->unusable_reason : moved_from;
}

bool gl_context::check_health() noexcept {
    if (!usable()) {
        return false;
    }
    try {
        make_current();
        const GLenum reset = glGetGraphicsResetStatus();
        if (reset != GL_NO_ERROR) {
            const char* name = reset == GL_GUILTY_CONTEXT_RESET     ? "GL_GUILTY_CONTEXT_RESET"
                               : reset == GL_INNOCENT_CONTEXT_RESET ? "GL_INNOCENT_CONTEXT_RESET"
                               : reset == GL_UNKNOWN_CONTEXT_RESET  ? "GL_UNKNOWN_CONTEXT_RESET"
                                                                    : "an unknown reset status";
            mark_unusable(std::string("glGetGraphicsResetStatus: ") + name);
        }
        for (const GLenum code : drain_gl_error_codes()) {
            if (is_fatal_gl_error(code)) {
                mark_unusable(gl_error_name(code) + " from glGetError");
            }
        }
    } catch (...) {
        // make_current has marked it; an allocation failure for a reason string leaves the
        // context as it was, and the next check tries again.
        return false;
    }
    return usable();
}

} // namespace halfway::renderer
