#pragma once

// What the gl tier's scene tests share: parsing a scene that must be valid, and one
// scene_renderer for a whole suite (creating a context per test would dominate the run time).

#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/gl/scene_renderer.hpp>

#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace halfway::test {

// The parsed scene; a test failure (with the problem document) when it does not parse.
inline protocol::scene parse_valid_scene(const std::string& text) {
    auto result = protocol::parse_scene(text);
    if (!result.value) {
        ADD_FAILURE() << protocol::problem_document(result.faults).dump(2) << "\n" << text;
        return {};
    }
    return *result.value;
}

class shared_renderer_test : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        renderer_ = std::make_unique<renderer::scene_renderer>(renderer::gl_context::create());
    }
    static void TearDownTestSuite() { renderer_.reset(); }
    static renderer::scene_renderer& shared_renderer() { return *renderer_; }

private:
    inline static std::unique_ptr<renderer::scene_renderer> renderer_;
};

} // namespace halfway::test
