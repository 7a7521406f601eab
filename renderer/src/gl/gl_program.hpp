#pragma once

// GLSL programs built from source. Failures come back as values with the driver's info log
// (never printed here): shader sources are the renderer's own, so a failure is a bug or a
// driver problem that the caller reports with the job.

#include "gl/gl_handle.hpp"

#include <span>
#include <string>
#include <string_view>
#include <variant>

namespace halfway::renderer {

struct program_error {
    std::string stage; // "vertex", "geometry", "fragment" (compile) or "link"
    std::string log;   // the driver's info log (or why the step could not run)
};

struct program_sources {
    std::string_view vertex = {};   // required
    std::string_view geometry = {}; // empty: no geometry shader
    std::string_view fragment = {}; // empty: no fragment shader (transform feedback only)
    // Outputs of the last vertex-processing stage to capture with transform feedback, set with
    // glTransformFeedbackVaryings(GL_INTERLEAVED_ATTRIBS) before linking; empty: none.
    std::span<const char* const> feedback_varyings = {};
};

// Compiles every given stage and links them into a program in the current context.
std::variant<gl_program, program_error> build_program(const program_sources& sources);

std::variant<gl_program, program_error> build_program(std::string_view vertex_source,
                                                      std::string_view fragment_source);

std::variant<gl_program, program_error>
build_program(std::string_view vertex_source, std::string_view fragment_source,
              std::span<const char* const> feedback_varyings);

} // namespace halfway::renderer
