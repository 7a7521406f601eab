#include "geometry/scaling.hpp"

#include <halfway/renderer/geometry/normal_matrix.hpp>

namespace halfway::renderer {

namespace {

double max_abs(const glm::dmat3& m) {
    return std::max({detail::max_abs(m[0]), detail::max_abs(m[1]), detail::max_abs(m[2])});
}

glm::dmat3 ldexp(const glm::dmat3& m, int e) {
    return {detail::ldexp(m[0], e), detail::ldexp(m[1], e), detail::ldexp(m[2], e)};
}

} // namespace

glm::dmat3 normal_matrix(const glm::dmat3& model_view) {
    const double big = max_abs(model_view);
    if (!(big > 0)) {
        return glm::dmat3(0.0);
    }
    // With every entry below 2 no cofactor product can overflow; the positive factor this
    // introduces (2^-2e on the cofactors, 2^-3e on the determinant) changes no sign.
    const glm::dmat3 m = ldexp(model_view, -detail::exponent_of(big));
    // Columns a, b, c: cof(M) = [b x c, c x a, a x b] = det(M) (M^-1)^T, since M^T cof(M) = det I.
    glm::dmat3 cof(glm::cross(m[1], m[2]), glm::cross(m[2], m[0]), glm::cross(m[0], m[1]));
    const double det = glm::dot(m[0], cof[0]);
    if (det < 0) {
        cof = -cof;
    }
    const double cof_big = max_abs(cof);
    if (!(cof_big > 0)) {
        return glm::dmat3(0.0);
    }
    return ldexp(cof, -detail::exponent_of(cof_big) - 1);
}

} // namespace halfway::renderer
