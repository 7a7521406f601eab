#include "gl/egl_platform.hpp"

#include <gtest/gtest.h>

namespace {

namespace egl = halfway::renderer::egl;

TEST(egl_platform, error_names) {
    EXPECT_EQ(egl::error_name(EGL_SUCCESS), "EGL_SUCCESS");
    EXPECT_EQ(egl::error_name(EGL_BAD_MATCH), "EGL_BAD_MATCH");
    EXPECT_EQ(egl::error_name(EGL_BAD_ATTRIBUTE), "EGL_BAD_ATTRIBUTE");
    EXPECT_EQ(egl::error_name(EGL_CONTEXT_LOST), "EGL_CONTEXT_LOST");
    EXPECT_EQ(egl::error_name(EGL_BAD_DEVICE_EXT), "EGL_BAD_DEVICE_EXT");
    EXPECT_EQ(egl::error_name(0x1234), "EGL error 0x1234");
}

TEST(egl_platform, has_extension_matches_whole_names_only) {
    const char* list = "EGL_KHR_image_base EGL_KHR_no_config_context EGL_MESA_query_driver";
    EXPECT_TRUE(egl::has_extension(list, "EGL_KHR_image_base"));
    EXPECT_TRUE(egl::has_extension(list, "EGL_KHR_no_config_context"));
    EXPECT_TRUE(egl::has_extension(list, "EGL_MESA_query_driver"));
    EXPECT_FALSE(egl::has_extension(list, "EGL_KHR_image"));
    EXPECT_FALSE(egl::has_extension(list, "EGL_MESA_query"));
    EXPECT_FALSE(egl::has_extension(list, "KHR_no_config_context"));
    EXPECT_FALSE(egl::has_extension(list, ""));
    EXPECT_FALSE(egl::has_extension(nullptr, "EGL_KHR_image_base"));
    EXPECT_TRUE(egl::has_extension("EGL_A ", "EGL_A"));
    EXPECT_FALSE(egl::has_extension("", "EGL_A"));
}

TEST(egl_platform, enumerated_devices_are_consistent) {
    const auto list = egl::enumerate_devices();
    if (list.unavailable) {
        EXPECT_TRUE(list.devices.empty());
        GTEST_SKIP() << *list.unavailable;
    }
    for (std::size_t i = 0; i < list.devices.size(); ++i) {
        const auto& d = list.devices[i];
        EXPECT_EQ(d.index, i);
        EXPECT_EQ(d.count, list.devices.size());
        EXPECT_NE(d.handle, EGL_NO_DEVICE_EXT);
        EXPECT_FALSE(d.hardware && d.software) << d.description();
        EXPECT_TRUE(d.description().starts_with("EGL device " + std::to_string(i) + " of "))
            << d.description();
        if (!d.drm_node.empty()) {
            EXPECT_TRUE(d.drm_node == d.drm_render_node || d.drm_node == d.drm_primary_node);
        }
    }
    EXPECT_EQ(eglGetError(), EGL_SUCCESS) << "enumeration left an EGL error behind";
}

} // namespace
