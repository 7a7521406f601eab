#include "gl/gl_handle.hpp"
#include "gl_test_support.hpp"

#include <gtest/gtest.h>

#include <type_traits>
#include <utility>

namespace {

namespace renderer = halfway::renderer;

// One kind of GL object: its handle type, how to make one, how GL says it exists.
struct buffer_kind {
    static constexpr const char* name = "gl_buffer";
    using handle = renderer::gl_buffer;
    static handle make() { return renderer::create_buffer(); }
    static bool exists(GLuint id) { return glIsBuffer(id) == GL_TRUE; }
};
struct vertex_array_kind {
    static constexpr const char* name = "gl_vertex_array";
    using handle = renderer::gl_vertex_array;
    static handle make() { return renderer::create_vertex_array(); }
    static bool exists(GLuint id) { return glIsVertexArray(id) == GL_TRUE; }
};
struct framebuffer_kind {
    static constexpr const char* name = "gl_framebuffer";
    using handle = renderer::gl_framebuffer;
    static handle make() { return renderer::create_framebuffer(); }
    static bool exists(GLuint id) { return glIsFramebuffer(id) == GL_TRUE; }
};
struct renderbuffer_kind {
    static constexpr const char* name = "gl_renderbuffer";
    using handle = renderer::gl_renderbuffer;
    static handle make() { return renderer::create_renderbuffer(); }
    static bool exists(GLuint id) { return glIsRenderbuffer(id) == GL_TRUE; }
};
struct texture_kind {
    static constexpr const char* name = "gl_texture";
    using handle = renderer::gl_texture;
    static handle make() { return renderer::create_texture(GL_TEXTURE_2D); }
    static bool exists(GLuint id) { return glIsTexture(id) == GL_TRUE; }
};
struct shader_kind {
    static constexpr const char* name = "gl_shader";
    using handle = renderer::gl_shader;
    static handle make() { return renderer::create_shader(GL_VERTEX_SHADER); }
    static bool exists(GLuint id) { return glIsShader(id) == GL_TRUE; }
};
struct program_kind {
    static constexpr const char* name = "gl_program";
    using handle = renderer::gl_program;
    static handle make() { return renderer::create_program(); }
    static bool exists(GLuint id) { return glIsProgram(id) == GL_TRUE; }
};
struct query_kind {
    static constexpr const char* name = "gl_query";
    using handle = renderer::gl_query;
    static handle make() { return renderer::create_query(GL_SAMPLES_PASSED); }
    static bool exists(GLuint id) { return glIsQuery(id) == GL_TRUE; }
};

// Each check runs for every kind in one test (one process per test under ctest, and each
// process pays for loading the driver), with the kind in any failure message.
template <template <typename> class Check>
void for_every_kind() {
    const auto run = []<typename Kind>(Kind) {
        SCOPED_TRACE(Kind::name);
        Check<Kind>::run();
    };
    run(buffer_kind{});
    run(vertex_array_kind{});
    run(framebuffer_kind{});
    run(renderbuffer_kind{});
    run(texture_kind{});
    run(shader_kind{});
    run(program_kind{});
    run(query_kind{});
}

template <typename Kind>
struct move_only_and_empty_by_default {
    static void run() {
        using handle = typename Kind::handle;
        static_assert(!std::is_copy_constructible_v<handle>);
        static_assert(!std::is_copy_assignable_v<handle>);
        static_assert(std::is_nothrow_move_constructible_v<handle>);
        static_assert(std::is_nothrow_move_assignable_v<handle>);
        static_assert(!std::is_convertible_v<handle, bool>, "operator bool is explicit");
        const handle none;
        EXPECT_EQ(none.id(), 0u);
        EXPECT_FALSE(none);
    }
};

template <typename Kind>
struct creation_and_destruction {
    static void run() {
        GLuint id = 0;
        {
            const auto handle = Kind::make();
            ASSERT_TRUE(handle);
            id = handle.id();
            EXPECT_NE(id, 0u);
            ASSERT_TRUE(Kind::exists(id));
        }
        EXPECT_FALSE(Kind::exists(id));
    }
};

template <typename Kind>
struct move_construction {
    static void run() {
        auto source = Kind::make();
        const GLuint id = source.id();
        typename Kind::handle target(std::move(source));
        EXPECT_EQ(source.id(), 0u); // NOLINT(bugprone-use-after-move)
        EXPECT_FALSE(source);       // NOLINT(bugprone-use-after-move)
        EXPECT_EQ(target.id(), id);
        EXPECT_TRUE(Kind::exists(id)) << "a move must not delete";
    }
};

template <typename Kind>
struct move_assignment {
    static void run() {
        auto source = Kind::make();
        auto target = Kind::make();
        const GLuint moved = source.id();
        const GLuint old = target.id();
        target = std::move(source);
        EXPECT_EQ(source.id(), 0u); // NOLINT(bugprone-use-after-move)
        EXPECT_EQ(target.id(), moved);
        EXPECT_TRUE(Kind::exists(moved));
        EXPECT_FALSE(Kind::exists(old));

        typename Kind::handle empty;
        target = std::move(empty);
        EXPECT_EQ(target.id(), 0u);
        EXPECT_FALSE(Kind::exists(moved));
    }
};

template <typename Kind>
struct reset_and_release {
    static void run() {
        auto handle = Kind::make();
        const GLuint id = handle.id();
        handle.reset();
        EXPECT_EQ(handle.id(), 0u);
        EXPECT_FALSE(Kind::exists(id));
        handle.reset(); // empty: nothing to do

        auto kept = Kind::make();
        const GLuint released = kept.release();
        EXPECT_EQ(kept.id(), 0u);
        EXPECT_TRUE(Kind::exists(released));
        typename Kind::handle adopted(released); // hand it back so it is deleted
        EXPECT_EQ(adopted.id(), released);
    }
};

using gl_handle_test = halfway::test::gl_test;

TEST_F(gl_handle_test, is_move_only_and_empty_by_default) {
    for_every_kind<move_only_and_empty_by_default>();
}

TEST_F(gl_handle_test, creation_makes_a_live_object_and_destruction_deletes_it) {
    for_every_kind<creation_and_destruction>();
}

TEST_F(gl_handle_test, move_construction_leaves_the_source_at_zero) {
    for_every_kind<move_construction>();
}

TEST_F(gl_handle_test, move_assignment_deletes_the_old_object) {
    for_every_kind<move_assignment>();
}

TEST_F(gl_handle_test, reset_deletes_and_release_gives_up_ownership) {
    for_every_kind<reset_and_release>();
}

} // namespace
