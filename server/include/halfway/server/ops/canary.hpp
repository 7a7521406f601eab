#pragma once

#include <halfway/protocol/scene.hpp>
#include <halfway/renderer/image.hpp>

#include <string>

namespace halfway::server {

// The canary behind /readyz: a 16x16 scene small enough to render in about a millisecond,
// whose pixels are known in closed form, so that a worker whose context "works" but draws
// wrong (a broken driver, a lost context that still answers) is caught rather than hidden
// behind a green health check.
//
// The scene: an orthographic camera on +z looking at a unit square facing it, one directional
// light along the view axis in eye coordinates, so N = L = V = H = +z on every covered pixel,
// N.L = N.H = 1 and each covered pixel is emission + ambient * k_a + I_a * k_a + I_d * k_d +
// I_s * k_s (docs/protocol.md section 3); the corners are the background.
const protocol::scene& canary_scene();

// Empty when `picture` (the canary rendered with 8-bit samples) is what the equation says to
// within one level; otherwise which pixel is wrong, how.
std::string check_canary(const renderer::image& picture);

} // namespace halfway::server
