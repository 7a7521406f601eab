#include "gl/gl_handle.hpp"
#include "gl_test_support.hpp"

#include <gtest/gtest.h>

#include <type_traits>
#include <utility>

namespace {

namespace renderer = halfway::renderer;

// One kind of GL object: its handle type, how to make one, how GL says it exists.
struct buffer_kind {
    using handle = renderer::gl_buffer;
    static handle make() { return renderer::create_buffer(); }
    static bool exists(GLuint id) { return glIsBuffer(id) == GL_TRUE; }
};
struct vertex_array_kind {
    using handle = renderer::gl_vertex_array;
    static handle make() { return renderer::create_vertex_array(); }
    static bool exists(GLuint id) { return glIsVertexArray(id) == GL_TRUE; }
};
struct framebuffer_kind {
    using handle = renderer::gl_framebuffer;
    static handle make() { return renderer::create_framebuffer(); }
    static bool exists(GLuint id) { return glIsFramebuffer(id) == GL_TRUE; }
};
struct renderbuffer_kind {
    using handle = renderer::gl_renderbuffer;
    static handle make() { return renderer::create_renderbuffer(); }
    static bool exists(GLuint id) { return glIsRenderbuffer(id) == GL_TRUE; }
};
struct texture_kind {
    using handle = renderer::gl_texture;
    static handle make() { return renderer::create_texture(GL_TEXTURE_2D); }
    static bool exists(GLuint id) { return glIsTexture(id) == GL_TRUE; }
};
struct shader_kind {
    using handle = renderer::gl_shader;
    static handle make() { return renderer::create_shader(GL_VERTEX_SHADER); }
    static bool exists(GLuint id) { return glIsShader(id) == GL_TRUE; }
};
struct program_kind {
    using handle = renderer::gl_program;
    static handle make() { return renderer::create_program(); }
    static bool exists(GLuint id) { return glIsProgram(id) == GL_TRUE; }
};
struct query_kind {
    using handle = renderer::gl_query;
    static handle make() { return renderer::create_query(GL_SAMPLES_PASSED); }
    static bool exists(GLuint id) { return glIsQuery(id) == GL_TRUE; }
};

template <typename Kind>
class gl_handle_test : public halfway::test::gl_test {};

using kinds = ::testing::Types<buffer_kind, vertex_array_kind, framebuffer_kind, renderbuffer_kind,
                               texture_kind, shader_kind, program_kind, query_kind>;
TYPED_TEST_SUITE(gl_handle_test, kinds);

TYPED_TEST(gl_handle_test, is_move_only_and_empty_by_default) {
    using handle = typename TypeParam::handle;
    static_assert(!std::is_copy_constructible_v<handle>);
    static_assert(!std::is_copy_assignable_v<handle>);
    static_assert(std::is_nothrow_move_constructible_v<handle>);
    static_assert(std::is_nothrow_move_assignable_v<handle>);
    static_assert(!std::is_convertible_v<handle, bool>, "operator bool is explicit");
    const handle none;
    EXPECT_EQ(none.id(), 0u);
    EXPECT_FALSE(none);
}

TYPED_TEST(gl_handle_test, creation_makes_a_live_object_and_destruction_deletes_it) {
    GLuint id = 0;
    {
        const auto handle = TypeParam::make();
        ASSERT_TRUE(handle);
        id = handle.id();
        EXPECT_NE(id, 0u);
        ASSERT_TRUE(TypeParam::exists(id));
    }
    EXPECT_FALSE(TypeParam::exists(id));
}

TYPED_TEST(gl_handle_test, move_construction_leaves_the_source_at_zero) {
    auto source = TypeParam::make();
    const GLuint id = source.id();
    typename TypeParam::handle target(std::move(source));
    EXPECT_EQ(source.id(), 0u); // NOLINT(bugprone-use-after-move)
    EXPECT_FALSE(source);       // NOLINT(bugprone-use-after-move)
    EXPECT_EQ(target.id(), id);
    EXPECT_TRUE(TypeParam::exists(id)) << "a move must not delete";
}

TYPED_TEST(gl_handle_test, move_assignment_deletes_the_old_object) {
    auto source = TypeParam::make();
    auto target = TypeParam::make();
    const GLuint moved = source.id();
    const GLuint old = target.id();
    target = std::move(source);
    EXPECT_EQ(source.id(), 0u); // NOLINT(bugprone-use-after-move)
    EXPECT_EQ(target.id(), moved);
    EXPECT_TRUE(TypeParam::exists(moved));
    EXPECT_FALSE(TypeParam::exists(old));

    typename TypeParam::handle empty;
    target = std::move(empty);
    EXPECT_EQ(target.id(), 0u);
    EXPECT_FALSE(TypeParam::exists(moved));
}

TYPED_TEST(gl_handle_test, reset_deletes_and_release_gives_up_ownership) {
    auto handle = TypeParam::make();
    const GLuint id = handle.id();
    handle.reset();
    EXPECT_EQ(handle.id(), 0u);
    EXPECT_FALSE(TypeParam::exists(id));
    handle.reset(); // empty: nothing to do

    auto kept = TypeParam::make();
    const GLuint released = kept.release();
    EXPECT_EQ(kept.id(), 0u);
    EXPECT_TRUE(TypeParam::exists(released));
    typename TypeParam::handle adopted(released); // hand it back so it is deleted
    EXPECT_EQ(adopted.id(), released);
}

} // namespace
