#include <halfway/protocol/transform.hpp>
#include <halfway/renderer/geometry/camera_matrices.hpp>

#include <cmath>
#include <numbers>

namespace halfway::renderer {

namespace {

// cot(fovy / 2) for fovy in degrees.
double focal_length(double fovy_degrees) {
    return 1.0 / std::tan(fovy_degrees * (std::numbers::pi / 360.0));
}

} // namespace

glm::dmat4 look_at(glm::dvec3 eye, glm::dvec3 at, glm::dvec3 up) {
    // unit_direction, not glm::normalize: an eye 1e-200 from `at` (which the parser accepts)
    // would square to 0 in glm::normalize. A parsed camera always has both directions; the
    // fallbacks only keep a hand-built degenerate one NaN-free.
    const glm::dvec3 f = protocol::unit_direction(at - eye).value_or(glm::dvec3(0, 0, -1));
    const glm::dvec3 s = protocol::unit_direction(glm::cross(f, up)).value_or(glm::dvec3(1, 0, 0));
    const glm::dvec3 u = glm::cross(s, f);
    glm::dmat4 view(1.0); // view[column][row]
    view[0][0] = s.x;
    view[1][0] = s.y;
    view[2][0] = s.z;
    view[0][1] = u.x;
    view[1][1] = u.y;
    view[2][1] = u.z;
    view[0][2] = -f.x;
    view[1][2] = -f.y;
    view[2][2] = -f.z;
    view[3][0] = -glm::dot(s, eye);
    view[3][1] = -glm::dot(u, eye);
    view[3][2] = glm::dot(f, eye);
    return view;
}

glm::dmat4 projection_matrix(const protocol::camera& camera, double aspect) {
    const double n = camera.near_plane;
    const double f = camera.far_plane;
    glm::dmat4 p(0.0);
    if (camera.projection == protocol::projection_kind::perspective) {
        const double c = focal_length(camera.fovy);
        p[0][0] = c / aspect;
        p[1][1] = c;
        p[2][2] = n / (f - n);
        p[3][2] = n * f / (f - n);
        p[2][3] = -1;
    } else {
        const double l = camera.left;
        const double r = camera.right;
        const double b = camera.bottom;
        const double t = camera.top;
        p[0][0] = 2 / (r - l);
        p[1][1] = 2 / (t - b);
        p[2][2] = 1 / (f - n);
        p[3][0] = -(r + l) / (r - l);
        p[3][1] = -(t + b) / (t - b);
        p[3][2] = f / (f - n);
        p[3][3] = 1;
    }
    return p;
}

glm::dmat4 gl_projection_matrix(const protocol::camera& camera, double aspect) {
    const double n = camera.near_plane;
    const double f = camera.far_plane;
    glm::dmat4 p(0.0);
    if (camera.projection == protocol::projection_kind::perspective) {
        const double c = focal_length(camera.fovy);
        p[0][0] = c / aspect;
        p[1][1] = c;
        p[2][2] = -(f + n) / (f - n);
        p[3][2] = -2 * f * n / (f - n);
        p[2][3] = -1;
    } else {
        const double l = camera.left;
        const double r = camera.right;
        const double b = camera.bottom;
        const double t = camera.top;
        p[0][0] = 2 / (r - l);
        p[1][1] = 2 / (t - b);
        p[2][2] = -2 / (f - n);
        p[3][0] = -(r + l) / (r - l);
        p[3][1] = -(t + b) / (t - b);
        p[3][2] = -(f + n) / (f - n);
        p[3][3] = 1;
    }
    return p;
}

} // namespace halfway::renderer
