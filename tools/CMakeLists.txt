# The offline command-line tool: `halfway validate` and `halfway render`.
add_executable(halfway halfway_main.cpp)
target_link_libraries(halfway PRIVATE halfway::protocol halfway::renderer)
halfway_target_defaults(halfway)

# What EGL display and GL driver gl_context picks on this machine, as JSON (for GPU machines).
add_executable(halfway-egl-probe egl_probe.cpp)
target_link_libraries(halfway-egl-probe PRIVATE halfway::renderer nlohmann_json::nlohmann_json)
halfway_target_defaults(halfway-egl-probe)
