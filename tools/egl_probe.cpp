// halfway-egl-probe: which EGL display and GL driver gl_context picks on this machine, as one
// JSON document on stdout. For checking a GPU machine before the server runs there.
//
//   halfway-egl-probe [--device=auto|surfaceless|N|/dev/dri/...]
//
// Without --device it reads HALFWAY_EGL_DEVICE as the server does. Exit status: 0 a context
// was created and is healthy, 1 none could be created (the JSON has the attempts), 2 usage.

#include <halfway/renderer/gl/gl_context.hpp>

#include <nlohmann/json.hpp>

#include <iostream>
#include <string_view>

int main(int argc, char** argv) {
    namespace renderer = halfway::renderer;
    using nlohmann::json;

    auto options = renderer::context_options_from_environment();
    for (int i = 1; i < argc; ++i) {
        const std::string_view arg = argv[i];
        if (arg.starts_with("--device=")) {
            options.device = arg.substr(std::string_view("--device=").size());
        } else {
            std::cerr << "usage: halfway-egl-probe [--device=auto|surfaceless|N|/dev/dri/...]\n";
            return 2;
        }
    }

    json out;
    out["requested_device"] = options.device;
    try {
        auto context = renderer::gl_context::create(options);
        const auto& info = context.info();
        out["ok"] = true;
        out["platform"] = info.platform;
        out["device"] = info.device;
        out["egl_vendor"] = info.egl_vendor;
        out["egl_version"] = info.egl_version;
        out["gl_vendor"] = info.gl_vendor;
        out["gl_renderer"] = info.gl_renderer;
        out["gl_version"] = info.gl_version;
        out["glsl_version"] = info.glsl_version;
        out["robust_access"] = info.robust_access;
        out["attempts"] = info.attempts;
        const bool healthy = context.check_health();
        out["healthy"] = healthy;
        if (!healthy) {
            out["unusable_reason"] = context.unusable_reason();
        }
        std::cout << out.dump(2) << '\n';
        return healthy ? 0 : 1;
    } catch (const renderer::context_error& error) {
        out["ok"] = false;
        out["error"] = error.what();
        out["attempts"] = error.attempts();
        std::cout << out.dump(2) << '\n';
        return 1;
    }
}
