// The renderer against independent references: per-vertex colours captured from the vertex
// stage against tests/support's CPU double-precision evaluation of docs/protocol.md section 3,
// fragment shading at pixel centres against the same equation at the exact point, compositing
// and coverage against analytic values. Tolerances are for Mesa llvmpipe (22.3.6, float32
// shader arithmetic): 1/255 per channel, as the renderer issue asks.

#include "png_reference_decoder.hpp"
#include "reference_lighting.hpp"
#include "scene_test_support.hpp"

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/encoding/encode.hpp>
#include <halfway/renderer/geometry/mesh_builder.hpp>
#include <halfway/renderer/gl/scene_renderer.hpp>
#include <halfway/renderer/prediction/auto_tessellation.hpp>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <string>
#include <vector>

namespace {

namespace protocol = halfway::protocol;
namespace renderer = halfway::renderer;
namespace test = halfway::test;

protocol::scene parse(const std::string& text) {
    return test::parse_valid_scene(text);
}

class SceneRenderer : public test::shared_renderer_test {
protected:
    renderer::scene_renderer& r() { return shared_renderer(); }

    renderer::image render(const protocol::scene& scene, bool float_samples = false) {
        auto result = r().render(scene, {.float_samples = float_samples});
        if (!result.picture) {
            ADD_FAILURE() << result.error;
            return {};
        }
        return *result.picture;
    }

    // Largest difference, over every vertex of every object, between the captured vertex
    // colour and the reference; also fails on any non-finite captured value.
    double worst_vertex_error(const protocol::scene& scene, bool clamp = true) {
        double worst = 0;
        for (std::size_t i = 0; i < scene.objects.size(); ++i) {
            const auto captured = r().capture_vertex_colours(scene, i, {.float_samples = !clamp});
            if (const auto* error = std::get_if<std::string>(&captured)) {
                ADD_FAILURE() << *error;
                return 1e9;
            }
            const auto& colours = std::get<std::vector<glm::vec4>>(captured);
            const renderer::mesh_data mesh = renderer::build_mesh(scene.objects[i].shape);
            EXPECT_EQ(colours.size(), mesh.positions.size());
            for (std::size_t v = 0; v < colours.size(); ++v) {
                const glm::dvec4 expected = test::reference_vertex_colour(
                    scene, scene.objects[i], mesh.positions[v], mesh.normals[v], clamp);
                for (int c = 0; c < 4; ++c) {
                    if (!std::isfinite(colours[v][c])) {
                        ADD_FAILURE() << "non-finite colour at vertex " << v;
                        return 1e9;
                    }
                    worst = std::max(worst, std::abs(double(colours[v][c]) - expected[c]));
                }
            }
        }
        return worst;
    }
};

// Every shading model x light kind x projection x transform kind of the PyTorch3D-style matrix,
// each per-vertex colour within 1/255 of the double-precision reference.
TEST_F(SceneRenderer, VertexColoursMatchTheReferenceAcrossTheMatrix) {
    const std::vector<std::string> lights{
        R"({"position": [1, 2, 3, 1], "ambient": [0.1, 0, 0], "diffuse": [1, 0.3, 0.2], "specular": [1, 1, 1]})",
        R"({"position": [-1, 1, 2, 0], "diffuse": [0.2, 0.9, 0.4], "specular": [0.5, 0.5, 1]})",
        R"({"position": [0, 0, 3, 1], "attenuation": [0.5, 0.3, 0.2], "diffuse": [1, 1, 1]})",
        R"({"position": [0.5, 2.5, 1, 1], "spot": {"direction": [-0.5, -2.5, -1], "cutoff": 25, "exponent": 8}, "diffuse": [1, 1, 0], "specular": [1, 1, 1]})",
        R"({"position": [0.3, 0.4, 0, 1], "frame": "eye", "diffuse": [0, 0.5, 1], "specular": [1, 1, 1]})",
    };
    const std::vector<std::string> transforms{
        R"([])",
        R"([{"rotate": {"angle": 30, "axis": [1, 1, 0]}}, {"scale": [1.5, 0.5, 1]}])",
        R"([{"scale": [-1, 1, 1]}, {"rotate": {"angle": 50, "axis": [0, 1, 0]}}])",
        R"([{"translate": [0.2, -0.1, 0]}, {"scale": [1, 1, 0]}])",
    };
    int cases = 0;
    for (const char* model : {"blinn-phong", "phong"}) {
        for (const char* projection : {"perspective", "orthographic"}) {
            for (const auto& light : lights) {
                for (const auto& transform : transforms) {
                    const std::string text =
                        std::string(R"({"model": ")") + model + R"(", "camera": {"projection": ")" +
                        projection + R"("}, "ambient": [0.05, 0.05, 0.05], "lights": [)" + light +
                        R"(], "objects": [{"mesh": {"sphere": {"slices": 24, "stacks": 12}},
                        "material": {"ambient": [0.2, 0.2, 0.2], "diffuse": [1, 0.8, 0],
                                     "specular": [1, 1, 1], "emission": [0.02, 0, 0.02],
                                     "shininess": 20}, "transform": )" +
                        transform + "}]}";
                    const auto scene = parse(text);
                    EXPECT_LE(worst_vertex_error(scene), 1.0 / 255) << text;
                    ++cases;
                }
            }
        }
    }
    EXPECT_EQ(cases, 2 * 2 * 5 * 4);
}

TEST_F(SceneRenderer, SeveralLightsOfEveryKindAtOnce) {
    const auto scene = parse(R"({"lights": [
        {"position": [1, 2, 3, 1], "diffuse": [0.4, 0, 0], "specular": [0.3, 0.3, 0.3]},
        {"position": [0, 1, 0, 0], "diffuse": [0, 0.4, 0]},
        {"position": [0, 0, 2, 1], "attenuation": [1, 0, 1], "diffuse": [0, 0, 0.6]},
        {"position": [0, 3, 0, 1], "spot": {"direction": [0, -1, 0], "cutoff": 40, "exponent": 2}}],
        "objects": [{"mesh": {"torus": {}}, "material": {"specular": [1, 1, 1], "shininess": 50},
                     "transform": [{"rotate": {"angle": 60, "axis": [1, 0, 0]}}]}]})");
    EXPECT_LE(worst_vertex_error(scene), 1.0 / 255);
}

TEST_F(SceneRenderer, UnclampedVertexColoursForFloatOutput) {
    const auto scene = parse(R"({"lights": [{"position": [0, 0, 5, 1], "diffuse": [4, 4, 4]}],
        "objects": [{"mesh": {"sphere": {}}, "material": {"emission": [0.5, 0, 0]}}]})");
    EXPECT_LE(worst_vertex_error(scene, /*clamp=*/false), 4.0 / 255);
    const auto picture = render(scene, /*float_samples=*/true);
    float brightest = 0;
    for (float v : picture.samples_float) {
        brightest = std::max(brightest, v);
    }
    EXPECT_GT(brightest, 2.0f) << "float output keeps colours above 1";
}

// Fragment shading at pixel centres: a plane that fills the view, lit by a point light close
// to it, so the colour changes fast across pixels; every pixel against the equation at the
// exact point where its centre's ray meets the plane.
TEST_F(SceneRenderer, FragmentShadingMatchesTheReferenceAtPixelCentres) {
    for (const char* projection : {"perspective", "orthographic"}) {
        const std::string text = std::string(R"({"image": {"width": 96, "height": 64},
            "shading": "fragment", "camera": {"projection": ")") +
                                 projection + R"("},
            "lights": [{"position": [0.3, 0.2, 0.4, 1], "diffuse": [1, 0.9, 0.8],
                        "specular": [1, 1, 1], "attenuation": [0.2, 0.5, 1]}],
            "objects": [{"mesh": {"plane": {"size": [20, 20]}},
                         "material": {"diffuse": [0.7, 0.7, 0.9], "specular": [0.8, 0.8, 0.8],
                                      "shininess": 30},
                         "transform": [{"rotate": {"angle": 90, "axis": [1, 0, 0]}}]}]})";
        const auto scene = parse(text);
        const auto picture = render(scene);
        ASSERT_EQ(picture.channels, 3u);
        const auto lights = test::reference_lights(scene);
        const double w = picture.width;
        const double h = picture.height;
        const double aspect = w / h;
        const double tan_half = std::tan(scene.view.fovy * M_PI / 360);
        int worst = 0;
        for (std::uint32_t y = 0; y < picture.height; ++y) {
            for (std::uint32_t x = 0; x < picture.width; ++x) {
                const double ndc_x = 2 * (x + 0.5) / w - 1;
                const double ndc_y = 1 - 2 * (y + 0.5) / h;
                // The plane is z = 0 in world, z = -3 in eye space (eye at (0, 0, 3)).
                glm::dvec3 p;
                if (scene.view.projection == protocol::projection_kind::orthographic) {
                    p = {ndc_x * aspect, ndc_y, -3};
                } else {
                    p = glm::dvec3(ndc_x * tan_half * aspect, ndc_y * tan_half, -1) * 3.0;
                }
                const glm::dvec4 expected = test::reference_shade_eye(
                    scene, lights, scene.objects[0].surface, p, {0, 0, 1});
                for (std::uint32_t c = 0; c < 3; ++c) {
                    const int got = picture.samples_8bit[(y * picture.width + x) * 3 + c];
                    worst =
                        std::max(worst, std::abs(got - int(test::reference_channel(expected[c]))));
                }
            }
        }
        EXPECT_LE(worst, 1) << projection;
    }
}

TEST_F(SceneRenderer, DegenerateCasesGiveFiniteDefinedColours) {
    // Each scene is read back as float; no NaN or Inf may appear anywhere, and the vertex
    // colours of each must match the reference's defined results.
    const std::vector<std::string> scenes{
        // light exactly at a vertex of the sphere (the +y pole): L = N there
        R"({"lights": [{"position": [0, 1, 0, 1]}], "objects": [{"mesh": {"sphere": {}},
            "material": {"specular": [1, 1, 1], "shininess": 10}}]})",
        // L + V = 0: a directional light from straight behind the camera's view direction
        R"({"camera": {"projection": "orthographic"}, "lights": [{"position": [0, 0, -1, 0]}],
            "objects": [{"mesh": {"sphere": {}}, "material": {"specular": [1, 1, 1]}}]})",
        // shininess 0 where N.H = 0 is still 0^0 = 1 inside N.L > 0
        R"({"lights": [{"position": [0, 0, 1, 0]}], "objects": [{"mesh": {"sphere": {}},
            "material": {"specular": [0.5, 0.5, 0.5], "shininess": 0}}]})",
        // a singular transform: normals of the flattened axis become zero
        R"({"lights": [{"position": [1, 1, 1, 0]}], "objects": [{"mesh": {"sphere": {}},
            "material": {"emission": [0.1, 0.1, 0.1]}, "transform": [{"scale": [0, 0, 1]}]}]})",
        // huge shininess, a huge quadratic attenuation, colours far above 1
        R"({"lights": [{"position": [0, 0, 2, 1], "attenuation": [1e-6, 0, 1e12], "diffuse": [1e3, 1e3, 1e3]}],
            "objects": [{"mesh": {"sphere": {}}, "material": {"specular": [1, 1, 1], "shininess": 1e6}}]})",
        // a point light at w = 1e-30: as good as directional, never inf
        R"({"lights": [{"position": [1, 1, 1, 1e-30], "attenuation": [1, 0, 0]}],
            "objects": [{"mesh": {"sphere": {}}}]})",
        // spot cutoff 0 and 90, exponent 1000
        R"({"lights": [{"position": [0, 0, 3, 1], "spot": {"direction": [0, 0, -1], "cutoff": 0}},
                       {"position": [0, 3, 0, 1], "spot": {"direction": [0, -1, 0], "cutoff": 90, "exponent": 1000}}],
            "objects": [{"mesh": {"sphere": {}}}]})",
    };
    for (const auto& text : scenes) {
        const auto scene = parse(text);
        for (bool float_samples : {false, true}) {
            const auto picture = render(scene, float_samples);
            for (float v : picture.samples_float) {
                ASSERT_TRUE(std::isfinite(v)) << text;
            }
        }
        EXPECT_LE(worst_vertex_error(scene), 1.0 / 255) << text;
    }
}

TEST_F(SceneRenderer, TranslucentObjectsCompositeBackToFrontWhateverTheirOrder) {
    // Two emissive squares facing the camera; no lights, so each is one exact colour.
    const std::string far_red = R"({"mesh": {"plane": {}}, "material": {"ambient": [0, 0, 0],
        "diffuse": [0, 0, 0, 0.5], "emission": [1, 0, 0]},
        "transform": [{"translate": [0, 0, -1]}, {"rotate": {"angle": 90, "axis": [1, 0, 0]}}]})";
    const std::string near_blue = R"({"mesh": {"plane": {}}, "material": {"ambient": [0, 0, 0],
        "diffuse": [0, 0, 0, 0.5], "emission": [0, 0, 1]},
        "transform": [{"rotate": {"angle": 90, "axis": [1, 0, 0]}}]})";
    for (const auto& objects : {far_red + "," + near_blue, near_blue + "," + far_red}) {
        const auto picture = render(parse(R"({"image": {"width": 32, "height": 32},
            "objects": [)" + objects + "]}"));
        ASSERT_EQ(picture.channels, 4u) << "translucent materials make the image RGBA";
        // Centre pixel: blue over (red over opaque black) = 0.5 blue + 0.5 (0.5 red), alpha 1.
        const std::size_t centre = (16 * 32 + 16) * 4;
        EXPECT_EQ(picture.samples_8bit[centre], 64) << objects;
        EXPECT_EQ(picture.samples_8bit[centre + 1], 0);
        EXPECT_EQ(picture.samples_8bit[centre + 2], 128);
        EXPECT_EQ(picture.samples_8bit[centre + 3], 255);
    }
}

TEST_F(SceneRenderer, TranslucentBackgroundGivesStraightAlphaRgba) {
    const auto picture = render(parse(R"({"image": {"width": 8, "height": 8,
        "background": [0.2, 0.4, 0.6, 0.5]}, "objects": []})"));
    ASSERT_EQ(picture.channels, 4u);
    EXPECT_EQ(picture.samples_8bit[0], 51); // round(0.2 * 255): straight, not premultiplied
    EXPECT_EQ(picture.samples_8bit[1], 102);
    EXPECT_EQ(picture.samples_8bit[2], 153);
    EXPECT_EQ(picture.samples_8bit[3], 128);
}

TEST_F(SceneRenderer, MultisamplingSmoothsEdgesAndKeepsArea) {
    // A white square turned by 30 degrees on black: without MSAA every pixel is 0 or 255; with
    // 4 samples the edge pixels take values in between, and the total brightness stays the
    // square's area (within the coverage quantization of 4 samples).
    const auto scene_for = [](int samples) {
        return R"({"image": {"width": 64, "height": 64, "samples": )" + std::to_string(samples) +
               R"(}, "camera": {"projection": "orthographic"},
               "objects": [{"mesh": {"plane": {"size": [1, 1]}},
                            "material": {"ambient": [0, 0, 0], "diffuse": [0, 0, 0], "emission": [1, 1, 1]},
                            "transform": [{"rotate": {"angle": 30, "axis": [0, 0, 1]}},
                                          {"rotate": {"angle": 90, "axis": [1, 0, 0]}}]}]})";
    };
    const double square_pixels = (64.0 / 2) * (64.0 / 2); // side 1 in a view 2 high
    // 8 samples exceed Mesa llvmpipe's GL_MAX_SAMPLES of 4: they come from 4 MSAA samples in
    // each of 2 supersampled columns, and must smooth at least as well as 4.
    int between_at_4 = 0;
    for (int samples : {1, 2, 4, 8}) {
        const auto picture = render(parse(scene_for(samples)));
        ASSERT_EQ(picture.width, 64u);
        int between = 0;
        double total = 0;
        for (std::size_t i = 0; i < picture.samples_8bit.size(); i += 3) {
            const int v = picture.samples_8bit[i];
            between += v != 0 && v != 255;
            total += v / 255.0;
        }
        if (samples == 1) {
            EXPECT_EQ(between, 0);
        } else {
            EXPECT_GT(between, 50) << samples;
        }
        if (samples == 4) {
            between_at_4 = between;
        }
        if (samples == 8) {
            EXPECT_GE(between, between_at_4) << "8 samples give at least 4's intermediate levels";
        }
        EXPECT_NEAR(total, square_pixels, square_pixels * 0.02) << samples;
    }
}

TEST_F(SceneRenderer, DepthPrecisionSeparatesSurfacesAMillimetreApartAtAHundred) {
    // near 1e-4, far 1e6: two squares 1e-3 apart at distance 100; the nearer wins everywhere,
    // whichever is drawn first.
    const std::string near_green = R"({"mesh": {"plane": {"size": [400, 400]}},
        "material": {"ambient": [0, 0, 0], "diffuse": [0, 0, 0], "emission": [0, 1, 0]},
        "transform": [{"translate": [0, 0, -97]}, {"rotate": {"angle": 90, "axis": [1, 0, 0]}}]})";
    const std::string far_red = R"({"mesh": {"plane": {"size": [400, 400]}},
        "material": {"ambient": [0, 0, 0], "diffuse": [0, 0, 0], "emission": [1, 0, 0]},
        "transform": [{"translate": [0, 0, -97.001]}, {"rotate": {"angle": 90, "axis": [1, 0, 0]}}]})";
    for (const auto& objects : {near_green + "," + far_red, far_red + "," + near_green}) {
        const auto picture = render(parse(R"({"image": {"width": 64, "height": 64},
            "camera": {"near": 1e-4, "far": 1e6}, "objects": [)" +
                                          objects + "]}"));
        int red = 0;
        for (std::size_t i = 0; i < picture.samples_8bit.size(); i += 3) {
            red += picture.samples_8bit[i] != 0 || picture.samples_8bit[i + 1] != 255;
        }
        EXPECT_EQ(red, 0) << objects;
    }
}

TEST_F(SceneRenderer, ASceneMovedBy1e7RendersLikeItsTwinAtTheOrigin) {
    const auto scene_at = [](double offset) {
        const auto o = [&](double v) {
            return std::to_string(v + offset);
        };
        return R"({"image": {"width": 128, "height": 128},
            "camera": {"eye": [)" +
               o(0) + ", " + o(0.5) + ", " + o(3) + R"(], "at": [)" + o(0) + ", " + o(0) + ", " +
               o(0) + R"(]},
            "lights": [{"position": [)" +
               o(1) + ", " + o(2) + ", " + o(3) + R"(, 1], "specular": [1, 1, 1]}],
            "objects": [{"mesh": {"sphere": {"slices": 48, "stacks": 24}},
                         "material": {"diffuse": [1, 0.8, 0], "specular": [1, 1, 1], "shininess": 40},
                         "transform": [{"translate": [)" +
               o(0) + ", " + o(0) + ", " + o(0) + "]}]}]}";
    };
    const auto origin = render(parse(scene_at(0)));
    const auto moved = render(parse(scene_at(1e7)));
    ASSERT_EQ(origin.samples_8bit.size(), moved.samples_8bit.size());
    std::size_t off = 0;
    for (std::size_t i = 0; i < origin.samples_8bit.size(); i += 3) {
        bool pixel_off = false;
        for (int c = 0; c < 3; ++c) {
            pixel_off |=
                std::abs(int(origin.samples_8bit[i + c]) - int(moved.samples_8bit[i + c])) > 1;
        }
        off += pixel_off;
    }
    EXPECT_LE(double(off) / double(origin.samples_8bit.size() / 3), 0.001);
}

TEST_F(SceneRenderer, ProgramsAreCachedPerShaderVariant) {
    const std::size_t before = r().cached_program_count();
    const std::string unique_variant = R"({"model": "phong", "shading": "fragment", "lights": [
        {"position": [0, 0, 1, 0]}, {"position": [1, 1, 1, 0]}, {"position": [2, 2, 2, 0]}],
        "objects": [{"mesh": {"box": {}}}], "image": {"width": 16, "height": 16}})";
    render(parse(unique_variant));
    EXPECT_EQ(r().cached_program_count(), before + 1);
    // The same kinds of lights with other colours and positions: the same program.
    render(parse(R"({"model": "phong", "shading": "fragment", "lights": [
        {"position": [0, 1, 0, 0], "diffuse": [1, 0, 0]}, {"position": [3, 1, 1, 0]},
        {"position": [2, 0, 2, 0]}], "objects": [{"mesh": {"sphere": {}}}],
        "image": {"width": 16, "height": 16}})"));
    EXPECT_EQ(r().cached_program_count(), before + 1);
}

TEST_F(SceneRenderer, RenderingIsDeterministicAcrossRunsAndContexts) {
    const auto scene = parse(std::string(protocol::default_scene_json()));
    const auto first =
        renderer::encode(render(scene), renderer::image_format::png, scene.output.compression);
    const auto second =
        renderer::encode(render(scene), renderer::image_format::png, scene.output.compression);
    ASSERT_TRUE(first.error.empty()) << first.error;
    EXPECT_EQ(first.bytes, second.bytes);
    renderer::scene_renderer other(renderer::gl_context::create());
    const auto elsewhere = other.render(scene);
    ASSERT_TRUE(elsewhere.picture.has_value()) << elsewhere.error;
    const auto third =
        renderer::encode(*elsewhere.picture, renderer::image_format::png, scene.output.compression);
    EXPECT_EQ(first.bytes, third.bytes) << "a second context gives the same bytes";
}

// "auto" left in the scene is chosen by render() itself, on a copy: the same pixels as the
// scene resolved beforehand (what the daemon and the CLI do to report the choice), and the
// caller's scene keeps its "auto".
TEST_F(SceneRenderer, UnresolvedAutoRendersAsItsResolution) {
    const auto scene = parse(R"({"image": {"width": 96, "height": 96},
        "lights": [{"position": [1, 2, 3, 1]}], "objects": [
        {"mesh": {"sphere": {"slices": "auto", "stacks": "auto"}},
         "material": {"specular": [1, 1, 1], "shininess": 40}},
        {"mesh": {"torus": {"slices": 24, "stacks": "auto", "max_error": 3}},
         "transform": [{"translate": [0.5, 0, 1]}]}]})");
    auto resolved = scene;
    ASSERT_EQ(renderer::resolve_auto_tessellation(resolved).size(), 2u);
    ASSERT_FALSE(renderer::has_auto_tessellation(resolved));
    const auto direct = render(scene);
    EXPECT_TRUE(renderer::has_auto_tessellation(scene)) << "the caller's scene is left as it was";
    EXPECT_EQ(direct.samples_8bit, render(resolved).samples_8bit);
    ASSERT_FALSE(direct.samples_8bit.empty());
}

// Decodes PNG or EXR bytes with OpenImageIO from memory.
struct decoded {
    int width = 0, height = 0, channels = 0;
    std::vector<float> pixels;
};

decoded decode(const std::vector<unsigned char>& bytes, const char* name) {
    decoded out;
    OIIO::Filesystem::IOMemReader memory(bytes.data(), bytes.size());
    // Keep the file's straight alpha as it is (OpenImageIO would premultiply on input).
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    OIIO::Filesystem::IOProxy* proxy = &memory;
    config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    auto input = OIIO::ImageInput::open(name, &config);
    if (!input) {
        ADD_FAILURE() << OIIO::geterror();
        return out;
    }
    const OIIO::ImageSpec& spec = input->spec();
    out.width = spec.width;
    out.height = spec.height;
    out.channels = spec.nchannels;
    out.pixels.resize(std::size_t(spec.width) * spec.height * spec.nchannels);
    input->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, out.pixels.data());
    return out;
}

TEST_F(SceneRenderer, PngIsRgbWhenOpaqueRgbaOtherwiseAndRoundTrips) {
    const auto opaque = parse(std::string(protocol::default_scene_json()));
    const auto picture = render(opaque);
    const auto png =
        renderer::encode(picture, renderer::image_format::png, opaque.output.compression);
    ASSERT_TRUE(png.error.empty()) << png.error;
    ASSERT_GT(png.bytes.size(), 33u);
    EXPECT_EQ(png.bytes[1], 'P');
    EXPECT_EQ(png.bytes[25], 2) << "IHDR colour type 2: RGB, no alpha channel";
    const auto back = decode(png.bytes, "in.png");
    ASSERT_EQ(back.channels, 3);
    for (std::size_t i = 0; i < picture.samples_8bit.size(); ++i) {
        ASSERT_EQ(std::lround(back.pixels[i] * 255), picture.samples_8bit[i]) << i;
    }

    const auto translucent = parse(R"({"image": {"width": 16, "height": 16,
        "background": [1, 0, 0, 0.25]}, "objects": []})");
    const auto rgba = renderer::encode(render(translucent), renderer::image_format::png,
                                       translucent.output.compression);
    EXPECT_EQ(rgba.bytes[25], 6) << "IHDR colour type 6: RGBA";
    // Straight alpha in the file: red stays 255 at alpha 64 (OpenImageIO's writer would
    // otherwise divide it by alpha once more).
    const auto straight = decode(rgba.bytes, "in.png");
    ASSERT_EQ(straight.channels, 4);
    EXPECT_EQ(std::lround(straight.pixels[0] * 255), 255);
    EXPECT_EQ(std::lround(straight.pixels[3] * 255), 64);
}

TEST_F(SceneRenderer, ExrKeepsUnclampedFloatColour) {
    const auto scene =
        parse(R"({"image": {"width": 8, "height": 8}, "camera": {"projection": "orthographic"},
        "objects": [{"mesh": {"plane": {"size": [10, 10]}},
                     "material": {"ambient": [0, 0, 0], "diffuse": [0, 0, 0], "emission": [3, 0.5, 0]},
                     "transform": [{"rotate": {"angle": 90, "axis": [1, 0, 0]}}]}]})");
    const auto exr = renderer::encode(render(scene, true), renderer::image_format::exr,
                                      scene.output.compression);
    ASSERT_TRUE(exr.error.empty()) << exr.error;
    const auto back = decode(exr.bytes, "in.exr");
    ASSERT_EQ(back.channels, 3);
    EXPECT_FLOAT_EQ(back.pixels[0], 3.0f);
    EXPECT_FLOAT_EQ(back.pixels[1], 0.5f);
}

// The background colour as given (docs/protocol.md section 8): a multisampled disc (a sphere
// lit by its emission only) over a
// translucent and over a fully transparent background, its PNG against the EXR of the same
// scene. The EXR is decoded by OpenImageIO and the PNG by the test's own decoder, so neither
// side is the renderer's read-back. Where the EXR shows no coverage (its alpha is the
// background's), the PNG holds the background's colour, round(c * 255), and its alpha; where
// coverage is partial, the PNG's colour (and the TIFF's: the same samples) is the EXR's
// premultiplied colour over its alpha,
// within half a level (8-bit rounding) plus 0.3 of a level (the EXR's half floats: 2^-11
// relative each for colour and alpha); and the EXR itself is premultiplied: the background's
// colour times its alpha where nothing covers a pixel, the disc's colour where it is covered.
TEST_F(SceneRenderer, StraightAlphaOutputsCarryTheBackgroundColourExrStaysPremultiplied) {
    for (const double background_alpha : {0.5, 0.0}) {
        SCOPED_TRACE(background_alpha);
        const auto scene = parse(
            R"({"image": {"width": 48, "height": 48, "samples": 4, "background": [0.2, 0.4, 0.8, )" +
            std::to_string(background_alpha) + R"(]}, "camera": {"projection": "orthographic"},
            "objects": [{"mesh": {"sphere": {"radius": 0.6, "slices": 64, "stacks": 32}},
                         "material": {"ambient": [0, 0, 0], "diffuse": [0, 0, 0],
                                      "specular": [0, 0, 0], "emission": [1, 0.5, 0.1]}}]})");
        const auto picture = render(scene);
        const auto png_file =
            renderer::encode(picture, renderer::image_format::png, scene.output.compression);
        ASSERT_TRUE(png_file.error.empty()) << png_file.error;
        const auto png = halfway::test_support::decode_png(png_file.bytes);
        ASSERT_TRUE(png.error.empty()) << png.error;
        ASSERT_EQ(png.channels, 4u);
        // TIFF is straight alpha too (marked unassociated): the same samples as the PNG.
        const auto tiff_file =
            renderer::encode(picture, renderer::image_format::tiff, scene.output.compression);
        ASSERT_TRUE(tiff_file.error.empty()) << tiff_file.error;
        const auto tiff = decode(tiff_file.bytes, "in.tif");
        ASSERT_EQ(tiff.pixels.size(), png.samples.size());
        for (std::size_t i = 0; i < png.samples.size(); ++i) {
            ASSERT_EQ(std::lround(tiff.pixels[i] * 255), png.samples[i]) << i;
        }
        const auto exr_file = renderer::encode(render(scene, true), renderer::image_format::exr,
                                               scene.output.compression);
        ASSERT_TRUE(exr_file.error.empty()) << exr_file.error;
        const auto exr = decode(exr_file.bytes, "in.exr");
        ASSERT_EQ(exr.channels, 4);
        ASSERT_EQ(png.samples.size(), exr.pixels.size());

        const std::array<double, 3> background{0.2, 0.4, 0.8};
        const std::array<double, 3> disc{1, 0.5, 0.1};
        const double half_float = 1.0 / 2048;
        std::size_t uncovered = 0, partial = 0, covered = 0;
        for (std::size_t at = 0; at < exr.pixels.size(); at += 4) {
            const double alpha = exr.pixels[at + 3];
            if (std::abs(alpha - background_alpha) <= half_float) {
                ++uncovered;
                for (std::size_t c = 0; c < 3; ++c) {
                    ASSERT_EQ(png.samples[at + c], std::lround(background[c] * 255)) << at;
                    ASSERT_NEAR(exr.pixels[at + c], background[c] * background_alpha, half_float)
                        << at;
                }
                ASSERT_EQ(png.samples[at + 3], std::lround(background_alpha * 255)) << at;
            } else if (alpha >= 1 - half_float) {
                ++covered;
                for (std::size_t c = 0; c < 3; ++c) {
                    ASSERT_NEAR(exr.pixels[at + c], disc[c], half_float) << at;
                    ASSERT_EQ(png.samples[at + c], std::lround(disc[c] * 255)) << at;
                }
            } else {
                ++partial;
                for (std::size_t c = 0; c < 3; ++c) {
                    const double straight = exr.pixels[at + c] / alpha;
                    ASSERT_NEAR(png.samples[at + c], 255 * straight, 0.5 + 0.3) << at;
                }
                ASSERT_NEAR(png.samples[at + 3], 255 * alpha, 0.5 + 0.3) << at;
            }
        }
        EXPECT_GT(uncovered, 500u);
        EXPECT_GT(covered, 500u);
        EXPECT_GT(partial, 20u) << "multisampled edges";
    }
}

} // namespace

namespace {

// The geometry cache (scene_renderer.hpp) draws the buffers of an earlier render of the same
// mesh: a scene that changes its lights, material and transform must come out exactly as a
// renderer without the cache draws it.
TEST(GeometryCache, ReusesUploadsAndChangesNoPixel) {
    const auto with_digest = [](protocol::scene scene) {
        for (auto& object : scene.objects) {
            if (auto* mesh = std::get_if<protocol::explicit_mesh>(&object.shape)) {
                mesh->digest = protocol::mesh_digest(*mesh);
            }
        }
        return scene;
    };
    const std::string mesh = R"({"positions": [-1,-1,0, 1,-1,0, 1,1,0.3, -1,1,0, 0,0,0.8],
        "faces": [[0,1,4], [1,2,4], [2,3,4], [3,0,4]]})";
    const auto scene_of = [&](const char* light, const char* turn) {
        return parse(
            std::string(R"({"image": {"width": 64, "height": 64}, "lights": [{"position": )") +
            light +
            R"(}], "objects": [{"mesh": {"torus": {"slices": 24}}, "transform": [{"rotate": {"angle": )" +
            turn + R"(, "axis": [1, 0, 0]}}]}, {"mesh": )" + mesh +
            R"(, "material": {"diffuse": [0.2, 0.9, 0.4], "specular": [1, 1, 1], "shininess": 30}}]})");
    };
    renderer::scene_renderer cached(renderer::gl_context::create());
    renderer::scene_renderer uncached(renderer::gl_context::create(), 0);

    const auto first = with_digest(scene_of("[1, 2, 3, 1]", "10"));
    const auto a = cached.render(first);
    ASSERT_TRUE(a.picture) << a.error;
    EXPECT_EQ(a.geometry_misses, 2u);
    EXPECT_EQ(a.geometry_hits, 0u);
    const std::uint64_t bytes = cached.geometry_cache_bytes();
    EXPECT_GT(bytes, 0u);

    const auto second = with_digest(scene_of("[-2, 1, 1, 0]", "70"));
    const auto b = cached.render(second);
    ASSERT_TRUE(b.picture) << b.error;
    EXPECT_EQ(b.geometry_hits, 2u);
    EXPECT_EQ(b.geometry_misses, 0u);
    EXPECT_EQ(cached.geometry_cache_bytes(), bytes);
    const auto reference = uncached.render(second);
    ASSERT_TRUE(reference.picture) << reference.error;
    EXPECT_EQ(reference.geometry_hits, 0u);
    EXPECT_EQ(b.picture->samples_8bit, reference.picture->samples_8bit);
    EXPECT_NE(b.picture->samples_8bit, a.picture->samples_8bit);
    EXPECT_EQ(uncached.geometry_cache_bytes(), 0u);

    // Another tessellation is other geometry; an explicit mesh without a digest is built
    // every time.
    auto no_digest = scene_of("[1, 2, 3, 1]", "10");
    std::get<protocol::torus>(no_digest.objects[0].shape).slices = 25;
    const auto c = cached.render(no_digest);
    EXPECT_EQ(c.geometry_hits, 0u);
    EXPECT_EQ(c.geometry_misses, 2u);
    EXPECT_EQ(cached.render(no_digest).geometry_hits, 1u); // the torus, now cached
}

TEST(GeometryCache, KeepsWithinItsBudget) {
    const auto sphere = [](int slices) {
        return parse(
            R"({"image": {"width": 16, "height": 16}, "objects": [{"mesh": {"sphere": {"slices": )" +
            std::to_string(slices) + "}}}]}");
    };
    // A 64 x 16 sphere: 65 x 17 vertices of 24 bytes and 2 x 64 x 15 triangles of 12 bytes, plus
    // 256; room for one and a half.
    renderer::scene_renderer one(renderer::gl_context::create(), 60'000);
    EXPECT_EQ(one.render(sphere(64)).geometry_misses, 1u);
    const std::uint64_t one_sphere = one.geometry_cache_bytes();
    EXPECT_GT(one_sphere, 30'000u);
    EXPECT_LE(one_sphere, 60'000u);
    EXPECT_EQ(one.render(sphere(64)).geometry_hits, 1u);
    EXPECT_EQ(one.render(sphere(63)).geometry_misses, 1u); // evicts the 64
    EXPECT_LE(one.geometry_cache_bytes(), 60'000u);
    EXPECT_EQ(one.render(sphere(64)).geometry_hits, 0u);
    // Larger than the whole budget: drawn, never kept.
    renderer::scene_renderer tiny(renderer::gl_context::create(), 1000);
    EXPECT_EQ(tiny.render(sphere(64)).geometry_misses, 1u);
    EXPECT_EQ(tiny.render(sphere(64)).geometry_hits, 0u);
    EXPECT_EQ(tiny.geometry_cache_bytes(), 0u);
}

TEST_F(SceneRenderer, EarlierJobsLeaveNothingBehindForTheNext) {
    const auto scene = parse(std::string(protocol::default_scene_json()));
    const auto before = render(scene);
    // Translucent, supersampled and multisampled jobs that leave other framebuffers and
    // programs behind.
    render(parse(R"({"image": {"samples": 8}, "objects": [{"mesh": {"box": {}}}]})"));
    render(parse(R"({"image": {"samples": 4, "background": [0, 0, 0, 0.5]}, "shading": "fragment",
        "objects": [{"mesh": {"torus": {}}, "material": {"diffuse": [1, 1, 1, 0.3]}}]})"));
    const auto after = render(scene);
    EXPECT_EQ(before.samples_8bit, after.samples_8bit);
    EXPECT_TRUE(r().usable());
}

} // namespace

namespace {

// Cancellation (render_options::should_stop): a large render stops at a boundary when asked,
// reports it as stopped rather than as a failure, and leaves the renderer and its geometry
// cache fit for the next job.
class StoppedRender : public test::shared_renderer_test {
protected:
    // A 2 x 256 x 255 = 130,560-triangle sphere: 8 batches of 16,384 triangles (the last one
    // short). The radius keeps its geometry apart from every other test's in the shared cache.
    static protocol::scene large_scene(double radius) {
        return parse(
            R"({"image": {"width": 128, "height": 128}, "objects": [{"mesh": {"sphere": {"radius": )" +
            std::to_string(radius) + R"(, "slices": 256, "stacks": 256}}}]})");
    }
    static constexpr std::uint32_t batch = 16'384;
    static constexpr std::uint32_t total_batches = 8;

    // A predicate that says stop from its `n`th question on, and counts the questions.
    struct stop_after {
        std::shared_ptr<int> asked = std::make_shared<int>(0);
        int n;
        bool operator()() const { return ++*asked >= n; }
    };
};

TEST_F(StoppedRender, BatchesDrawTheSamePixelsAsOneCall) {
    renderer::scene_renderer& r = shared_renderer();
    const auto scene = large_scene(0.9);
    const auto whole = r.render(scene);
    ASSERT_TRUE(whole.picture) << whole.error;
    EXPECT_EQ(whole.draw_batches, 1u); // no predicate: one draw call
    const auto batched =
        r.render(scene, {.should_stop = [] { return false; }, .draw_batch_triangles = batch});
    ASSERT_TRUE(batched.picture) << batched.error;
    EXPECT_FALSE(batched.stopped);
    EXPECT_EQ(batched.draw_batches, total_batches);
    EXPECT_EQ(batched.picture->samples_8bit, whole.picture->samples_8bit);
}

TEST_F(StoppedRender, StopsBetweenDrawBatchesAndTheNextRenderIsWhole) {
    renderer::scene_renderer& r = shared_renderer();
    const auto scene = large_scene(0.91);
    const auto reference = r.render(scene);
    ASSERT_TRUE(reference.picture) << reference.error;

    // Cached now, so the questions are: the start, the object, then one before each batch.
    const stop_after stop{.n = 5};
    const auto stopped = r.render(scene, {.should_stop = stop, .draw_batch_triangles = batch});
    EXPECT_TRUE(stopped.stopped);
    EXPECT_FALSE(stopped.picture);
    EXPECT_TRUE(stopped.error.empty()) << stopped.error;
    EXPECT_GT(stopped.draw_batches, 0u);
    EXPECT_LT(stopped.draw_batches, total_batches);
    EXPECT_EQ(*stop.asked, 5);
    EXPECT_TRUE(r.usable());

    // The same renderer draws the same scene whole, and another scene as it should.
    const auto again = r.render(scene);
    ASSERT_TRUE(again.picture) << again.error;
    EXPECT_EQ(again.picture->samples_8bit, reference.picture->samples_8bit);
    const auto other = parse(std::string(protocol::default_scene_json()));
    renderer::scene_renderer fresh(renderer::gl_context::create());
    const auto expected = fresh.render(other);
    const auto after = r.render(other);
    ASSERT_TRUE(after.picture && expected.picture);
    EXPECT_EQ(after.picture->samples_8bit, expected.picture->samples_8bit);
}

TEST_F(StoppedRender, StopsWhileBuildingGeometryAndCachesNothingHalfBuilt) {
    renderer::scene_renderer& r = shared_renderer();
    const auto scene = large_scene(0.92);
    const std::uint64_t cached_before = r.geometry_cache_bytes();
    // The start and the object pass; the sphere's builder asks next, every 64k of work.
    const stop_after stop{.n = 3};
    const auto stopped = r.render(scene, {.should_stop = stop, .draw_batch_triangles = batch});
    EXPECT_TRUE(stopped.stopped);
    EXPECT_EQ(stopped.draw_batches, 0u);
    EXPECT_EQ(*stop.asked, 3);
    EXPECT_EQ(r.geometry_cache_bytes(), cached_before);

    const auto whole = r.render(scene);
    ASSERT_TRUE(whole.picture) << whole.error;
    EXPECT_EQ(whole.geometry_misses, 1u); // built now, whole
    renderer::scene_renderer fresh(renderer::gl_context::create(), 0);
    const auto expected = fresh.render(scene);
    ASSERT_TRUE(expected.picture) << expected.error;
    EXPECT_EQ(whole.picture->samples_8bit, expected.picture->samples_8bit);
}

// render_options::while_drawing (the daemon predicts Halfway-Error there): called once, after
// the draws are queued, with the pixels the same as without it; not called when the render
// stops before its draws.
TEST_F(StoppedRender, WhileDrawingRunsOnceAfterTheDrawsAndNotForARenderStoppedBefore) {
    renderer::scene_renderer& r = shared_renderer();
    const auto scene = large_scene(0.93);
    const auto reference = r.render(scene);
    ASSERT_TRUE(reference.picture) << reference.error;

    int calls = 0;
    std::uint32_t batches_queued_at_call = 0;
    const auto stop = stop_after{.n = 1'000'000};
    const auto drawn =
        r.render(scene, {.should_stop = stop, .draw_batch_triangles = batch, .while_drawing = [&] {
                             ++calls;
                             batches_queued_at_call = static_cast<std::uint32_t>(*stop.asked);
                         }});
    ASSERT_TRUE(drawn.picture) << drawn.error;
    EXPECT_EQ(calls, 1);
    // Asked at the start, for the object, then before each batch: every batch was queued.
    EXPECT_EQ(batches_queued_at_call, 2 + total_batches);
    EXPECT_EQ(drawn.picture->samples_8bit, reference.picture->samples_8bit);

    calls = 0;
    const auto stopped = r.render(
        scene,
        {.should_stop = stop_after{.n = 4}, .draw_batch_triangles = batch, .while_drawing = [&] {
             ++calls;
         }});
    EXPECT_TRUE(stopped.stopped);
    EXPECT_EQ(calls, 0);
    EXPECT_TRUE(r.usable());
}

TEST_F(StoppedRender, SmallObjectsAreOneCallEvenWithAPredicate) {
    const auto result = shared_renderer().render(parse(std::string(protocol::default_scene_json())),
                                                 {.should_stop = [] {
                                                     return false;
                                                 }});
    ASSERT_TRUE(result.picture) << result.error;
    EXPECT_EQ(result.draw_batches, 1u);
}

} // namespace

// renderer/geometry/draw_rules.hpp leaves out back faces and the depth test where they cannot
// change a pixel. By default (no culling; the depth test left out only for translucent-only scenes)
// every 8-bit and float sample is the same as with every face drawn and the depth test on
// (render_options::full_pipeline), which also draws without the scissor to the objects' window
// bounds. With cull_back_faces, where the rules must not apply
// (overlapping spheres, a camera inside a sphere, a translucent sphere, a near plane cutting a
// box, a spindle torus) so is every sample; where they apply (a lone sphere, a mirrored cone, a
// box under multisampling) so is every sample but the few on the silhouette where the full
// pipeline's depth test, comparing a front face with the back face it meets there at nearly the
// same depth, lets the back face through by rounding (3 of the box's 27648): the culled
// image's sample is the front face's.
TEST_F(SceneRenderer, LeftOutWorkChangesNoPixel) {
    const std::string light = R"("lights": [{"position": [1, 2, 3, 1]}])";
    const struct {
        const char* objects;
        bool rules_apply;
    } cases[] = {
        {R"("objects": [{"mesh": {"sphere": {"slices": 32, "stacks": 16}}, "material": {"diffuse": [1, 0.8, 0], "specular": [1, 1, 1], "shininess": 50}}])",
         true},
        {R"("objects": [{"mesh": {"cone": {}}, "transform": [{"scale": [-1, 1, 1]}, {"rotate": {"angle": 30, "axis": [1, 0, 0]}}]}])",
         true},
        {R"("image": {"width": 96, "height": 96, "samples": 4}, "objects": [{"mesh": {"box": {}}, "transform": [{"rotate": {"angle": 35, "axis": [1, 2, 0]}}]}])",
         true},
        {R"("objects": [{"mesh": {"sphere": {}}, "transform": [{"translate": [-0.3, 0, 0]}], "material": {"diffuse": [1, 0.2, 0.2, 0.7]}},
                        {"mesh": {"sphere": {}}, "transform": [{"translate": [0.3, 0, 0.2]}], "material": {"diffuse": [0.2, 0.2, 1]}}])",
         false},
        {R"("camera": {"eye": [0, 0, 0.5], "at": [0, 0, -1]}, "objects": [{"mesh": {"sphere": {"radius": 2}}}])",
         false},
        {R"("objects": [{"mesh": {"sphere": {}}, "material": {"diffuse": [1, 0.8, 0, 0.5]}}])",
         false},
        {R"("camera": {"eye": [0, 0, 3], "near": 2.6}, "objects": [{"mesh": {"box": {}}, "transform": [{"rotate": {"angle": 30, "axis": [1, 1, 0]}}]}])",
         false},
        {R"("objects": [{"mesh": {"torus": {"major_radius": 0.1, "minor_radius": 0.8, "slices": 12, "stacks": 12}}, "transform": [{"rotate": {"angle": 60, "axis": [1, 0, 0]}}]}])",
         false},
        // The scissor to the objects' window bounds (window_bounds): an object across the
        // window's edge in a wide image, two in opposite corners with a third out of view,
        // supersampled columns (8 samples), an orthographic camera.
        {R"("image": {"width": 160, "height": 96}, "objects": [{"mesh": {"sphere": {"radius": 0.6}}, "transform": [{"translate": [-1.5, 0.4, 0]}]}])",
         true},
        {R"("objects": [{"mesh": {"sphere": {"radius": 0.3}}, "transform": [{"translate": [-0.9, -0.9, 0]}]},
                        {"mesh": {"sphere": {"radius": 0.3}}, "transform": [{"translate": [0.9, 0.9, 0]}]},
                        {"mesh": {"box": {}}, "transform": [{"translate": [9, 0, 0]}]}])",
         true},
        {R"("image": {"width": 64, "height": 64, "samples": 8}, "objects": [{"mesh": {"sphere": {"radius": 0.4}}, "transform": [{"translate": [0.7, -0.2, 0]}]}])",
         true},
        {R"("camera": {"projection": "orthographic"}, "objects": [{"mesh": {"cone": {}}, "transform": [{"translate": [0.5, 0.3, 0]}, {"scale": [0.4, 0.4, 0.4]}]}])",
         true},
    };
    for (const auto& c : cases) {
        std::string text = std::string("{") + light + ", " + c.objects + "}";
        if (text.find("\"image\"") == std::string::npos) {
            text.insert(1, R"("image": {"width": 128, "height": 128}, )");
        }
        const protocol::scene scene = parse(text);
        for (const bool float_samples : {false, true}) {
            const auto plain = r().render(scene, {.float_samples = float_samples});
            const auto cut =
                r().render(scene, {.float_samples = float_samples, .cull_back_faces = true});
            const auto full =
                r().render(scene, {.float_samples = float_samples, .full_pipeline = true});
            ASSERT_TRUE(plain.picture && cut.picture && full.picture)
                << plain.error << cut.error << full.error;
            EXPECT_EQ(plain.picture->samples_8bit, full.picture->samples_8bit) << text;
            EXPECT_EQ(plain.picture->samples_float, full.picture->samples_float) << text;
            const renderer::image& a = *cut.picture;
            const renderer::image& b = *full.picture;
            ASSERT_EQ(a.sample_count(), b.sample_count());
            const auto sample = [&](const renderer::image& im, std::size_t i) {
                return float_samples ? double(im.samples_float[i]) : double(im.samples_8bit[i]);
            };
            // A pixel of the silhouette: it or one of its 8 neighbours shows the (black)
            // background in the full pipeline's image.
            const auto on_silhouette = [&](std::size_t x, std::size_t y) {
                for (std::size_t v = y > 0 ? y - 1 : 0;
                     v <= std::min<std::size_t>(y + 1, b.height - 1); ++v) {
                    for (std::size_t u = x > 0 ? x - 1 : 0;
                         u <= std::min<std::size_t>(x + 1, b.width - 1); ++u) {
                        bool background = true;
                        for (std::size_t k = 0; k < 3; ++k) {
                            background =
                                background && sample(b, (v * b.width + u) * b.channels + k) == 0;
                        }
                        if (background) {
                            return true;
                        }
                    }
                }
                return false;
            };
            std::size_t differ = 0;
            for (std::size_t i = 0; i < a.sample_count(); ++i) {
                if (sample(a, i) == sample(b, i)) {
                    continue;
                }
                ++differ;
                const std::size_t pixel = i / a.channels;
                EXPECT_TRUE(c.rules_apply && on_silhouette(pixel % a.width, pixel / a.width))
                    << text << ": sample " << i << " is " << sample(a, i) << ", " << sample(b, i)
                    << " with every face and the depth test";
            }
            EXPECT_LE(differ, 8u) << text;
        }
    }
}
