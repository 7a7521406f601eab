#pragma once

#include <halfway/protocol/scene.hpp>

#include <glm/glm.hpp>

namespace halfway::renderer {

// gluLookAt, right-handed: f = normalize(at - eye), s = normalize(f x up), u = s x f; the
// rows of the rotation are s, u, -f and the translation is -R eye, so eye goes to the origin
// and `at` onto the -z axis.
glm::dmat4 look_at(glm::dvec3 eye, glm::dvec3 at, glm::dvec3 up);

// The projection for glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE) with reversed Z: after the
// perspective divide, depth is 1 at the near plane and 0 at the far plane (a float depth
// buffer cleared to 0 with GL_GREATER then keeps nearly uniform relative precision over depth).
// With n = near, f = far, eye-space z:
// - perspective (fovy in degrees, aspect = width / height, c = cot(fovy / 2)):
//       x_c = c / aspect x,  y_c = c y,  z_c = n / (f - n) z + n f / (f - n),  w_c = -z,
//   so depth = n (f + z) / ((f - n) (-z)): 1 at z = -n, 0 at z = -f;
// - orthographic (left, right, bottom, top of the camera; `aspect` unused, the parser has
//   already filled those from it):
//       x_c = (2 x - (r + l)) / (r - l),  y_c = (2 y - (t + b)) / (t - b),
//       z_c = (z + f) / (f - n),  w_c = 1.
glm::dmat4 projection_matrix(const protocol::camera& camera, double aspect);

// The same projections in the classic OpenGL convention (gluPerspective / glOrtho: depth -1 at
// near, +1 at far), for reference tests against GLM and fixed-function OpenGL.
glm::dmat4 gl_projection_matrix(const protocol::camera& camera, double aspect);

} // namespace halfway::renderer
