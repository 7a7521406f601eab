#include <halfway/renderer/gl/scene_renderer.hpp>
#include <halfway/server/ops/canary.hpp>

#include <gtest/gtest.h>

namespace halfway::server {
namespace {

// The readiness canary on the real renderer: it must pass on a working context (or /readyz
// could never be green), in vertex and in fragment shading, and fail when the renderer is
// asked for something else than the canary's pixels say.
TEST(CanaryRender, PassesOnAWorkingContext) {
    renderer::scene_renderer scene_renderer(renderer::gl_context::create({}));
    for (const auto shading : {protocol::shading_mode::vertex, protocol::shading_mode::fragment}) {
        auto scene = canary_scene();
        scene.shading = shading;
        auto rendered = scene_renderer.render(scene);
        ASSERT_TRUE(rendered.picture) << rendered.error;
        EXPECT_EQ(check_canary(*rendered.picture), "");
    }
}

TEST(CanaryRender, FailsWhenTheLightingIsWrong) {
    renderer::scene_renderer scene_renderer(renderer::gl_context::create({}));
    auto scene = canary_scene();
    scene.lights.front().diffuse = {0.5, 0.5, 0.5, 1};
    auto rendered = scene_renderer.render(scene);
    ASSERT_TRUE(rendered.picture) << rendered.error;
    EXPECT_NE(check_canary(*rendered.picture).find("lit pixel"), std::string::npos);
}

} // namespace
} // namespace halfway::server
