#pragma once

#include <glm/glm.hpp>

namespace halfway::renderer {

// The matrix that carries object-space normals to eye space (docs/protocol.md section 3) for the
// model-view matrix's upper 3x3 M, up to a positive factor (the shader normalizes):
// - det M != 0: sign(det M) cof(M) = |det M| (M^-1)^T, right under non-uniform scale and
//   mirroring (the cofactor matrix alone would flip normals when det M < 0);
// - det M == 0: cof(M), which still maps every normal to the normal of the flattened image
//   (for rank 2) where no inverse exists;
// - rank <= 1: cof(M) is zero and so is the result; the lighting then gives only emission
//   and ambient terms.
// The result is scaled by a power of two (exactly) so that its largest |entry| lies in
// [0.5, 1): converting it to float can neither overflow nor flush it to zero. M is likewise
// pre-scaled so the cofactors' products cannot overflow for any finite input.
glm::dmat3 normal_matrix(const glm::dmat3& model_view);

} // namespace halfway::renderer
