#include "geometry/scaling.hpp"

#include <halfway/renderer/geometry/newell.hpp>
#include <halfway/renderer/geometry/triangulate.hpp>

#include <cfloat>
#include <cmath>

namespace halfway::renderer {

namespace {

// The polygon in the coordinate plane most nearly perpendicular to its normal, relative to
// its first vertex and scaled by powers of two so that the largest relative coordinate lies in
// [1, 2) (as in newell_normal): the orientation products below are then as precise as the
// polygon's own size allows and cannot overflow.
struct projected_polygon {
    std::vector<glm::dvec2> points;
    // +1 when the projected polygon winds counter-clockwise, -1 when clockwise, so that
    // sign * cross > 0 means "turns the polygon's way".
    double sign = 1;
    // How far a coordinate may be off from rounding: DBL_EPSILON times the largest absolute
    // coordinate in the same units (an input far from the origin carries the rounding of its
    // magnitude, not of its size), and times 4 for the rounding of whatever computed the input.
    double noise = 0;
    // The orientation tests below treat |sign * cross| <= tolerance as exactly straight: a
    // cross product of differences of length <= 4 moves by at most about 8 * 4 * noise when
    // its three points move by noise each. Without it, collinear vertices of a rotated or
    // translated face turn at random by 1e-16 and come out as slivers of either orientation.
    double tolerance = 0;
    bool flat = false; // no plane: every point collinear or coincident

    double orient(std::size_t a, std::size_t b, std::size_t c) const {
        return turn(points[b] - points[a], points[c] - points[b]);
    }
    double turn(glm::dvec2 u, glm::dvec2 v) const { return sign * (u.x * v.y - u.y * v.x); }
};

projected_polygon project(std::span<const glm::dvec3> polygon, glm::dvec3 normal) {
    projected_polygon out;
    const std::size_t n = polygon.size();
    if (!detail::is_finite(normal) || normal == glm::dvec3(0.0)) {
        normal = newell_normal(polygon);
    }
    if (normal == glm::dvec3(0.0) || !detail::is_finite(normal)) {
        out.flat = true;
        return out;
    }
    int axis = 0;
    for (int k = 1; k < 3; ++k) {
        if (std::abs(normal[k]) > std::abs(normal[axis])) {
            axis = k;
        }
    }
    // (u, v, axis) is a cyclic permutation of (x, y, z), so a polygon counter-clockwise around
    // +axis is counter-clockwise in (u, v); swapping u and v mirrors it for a normal along -axis.
    int u = (axis + 1) % 3;
    int v = (axis + 2) % 3;
    if (normal[axis] < 0) {
        std::swap(u, v);
    }
    double big = 0;
    for (const glm::dvec3& p : polygon) {
        big = std::max(big, detail::max_abs(p)); // all three: each carries the others' rounding
    }
    if (!(big > 0)) {
        out.flat = true;
        return out;
    }
    const int e1 = -detail::exponent_of(big);
    const glm::dvec2 origin(std::ldexp(polygon[0][u], e1), std::ldexp(polygon[0][v], e1));
    double spread = 0;
    out.points.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
        out.points[k] =
            glm::dvec2(std::ldexp(polygon[k][u], e1), std::ldexp(polygon[k][v], e1)) - origin;
        spread = std::max({spread, std::abs(out.points[k].x), std::abs(out.points[k].y)});
    }
    if (spread == 0) {
        out.flat = true;
        return out;
    }
    const int e2 = -detail::exponent_of(spread);
    for (glm::dvec2& p : out.points) {
        p = {std::ldexp(p.x, e2), std::ldexp(p.y, e2)};
    }
    out.noise = 4 * DBL_EPSILON * std::max(std::ldexp(big, e1 + e2), 2.0);
    out.tolerance = 32 * out.noise;
    double area = 0;
    for (std::size_t k = 0; k < n; ++k) {
        const glm::dvec2 a = out.points[k];
        const glm::dvec2 b = out.points[k + 1 == n ? 0 : k + 1];
        area += (a.x - b.x) * (a.y + b.y);
    }
    // The sum is twice the signed area (Newell's sum for the axis).
    out.sign = area < 0 ? -1.0 : 1.0;
    return out;
}

std::vector<local_triangle> fan(std::size_t n) {
    std::vector<local_triangle> out;
    out.reserve(n - 2);
    for (std::uint32_t i = 1; i + 1 < n; ++i) {
        out.push_back({0, i, i + 1});
    }
    return out;
}

// Graphics Gems IV (Schorn and Fisher): a polygon is convex iff it never turns against its
// orientation, never doubles back along a line, and each coordinate of its edge directions
// changes sign at most twice (which rejects polygons that wind around more than once).
// Straight within the tolerance counts as straight, and components and edges within the noise
// count as zero, so rounding cannot turn a convex face with collinear vertices into a
// concave one.
bool convex(const projected_polygon& poly) {
    const std::vector<glm::dvec2>& p = poly.points;
    const std::size_t n = p.size();
    std::vector<glm::dvec2> edges;
    edges.reserve(n);
    for (std::size_t k = 0; k < n; ++k) {
        const glm::dvec2 e = p[k + 1 == n ? 0 : k + 1] - p[k];
        if (std::max(std::abs(e.x), std::abs(e.y)) > poly.noise) {
            edges.push_back(e); // a repeated point turns nowhere
        }
    }
    if (edges.size() < 3) {
        return false;
    }
    int x_changes = 0;
    int y_changes = 0;
    double last_x = 0;
    double last_y = 0;
    auto count = [&](double d, double& last, int& changes) {
        if (std::abs(d) > poly.noise) {
            changes += (last != 0 && (d > 0) != (last > 0)) ? 1 : 0;
            last = d;
        }
    };
    // Twice round for the sign changes, so that the wrap-around is counted: the first pass
    // only finds the last signs, the second counts.
    for (int pass = 0; pass < 2; ++pass) {
        if (pass == 1) {
            x_changes = 0;
            y_changes = 0;
        }
        for (std::size_t k = 0; k < edges.size(); ++k) {
            count(edges[k].x, last_x, x_changes);
            count(edges[k].y, last_y, y_changes);
        }
    }
    for (std::size_t k = 0; k < edges.size(); ++k) {
        const glm::dvec2 a = edges[k];
        const glm::dvec2 b = edges[k + 1 == edges.size() ? 0 : k + 1];
        const double turn = poly.turn(a, b);
        if (turn < -poly.tolerance) {
            return false;
        }
        if (turn <= poly.tolerance && a.x * b.x + a.y * b.y < 0) {
            return false;
        }
    }
    return x_changes <= 2 && y_changes <= 2;
}

class ear_clipper {
public:
    explicit ear_clipper(const projected_polygon& poly)
        : poly_(poly), n_(poly.points.size()), prev_(n_), next_(n_), ear_(n_) {
        for (std::size_t k = 0; k < n_; ++k) {
            prev_[k] = k == 0 ? n_ - 1 : k - 1;
            next_[k] = k + 1 == n_ ? 0 : k + 1;
        }
    }

    std::vector<local_triangle> run() {
        std::vector<local_triangle> out;
        out.reserve(n_ - 2);
        std::size_t cur = 0;
        std::size_t remaining = n_;
        refresh_all(cur, remaining);
        bool refreshed = false;
        while (remaining > 3) {
            std::size_t ear = cur;
            bool found = false;
            for (std::size_t k = 0; k < remaining; ++k, ear = next_[ear]) {
                if (ear_[ear]) {
                    found = true;
                    break;
                }
            }
            if (!found) {
                if (!refreshed) {
                    refreshed = true;
                    refresh_all(cur, remaining);
                    continue;
                }
                emit_fan(cur, remaining, out);
                return out;
            }
            const std::size_t a = prev_[ear];
            const std::size_t b = next_[ear];
            out.push_back({index(a), index(ear), index(b)});
            next_[a] = b;
            prev_[b] = a;
            --remaining;
            ear_[a] = is_ear(a);
            ear_[b] = is_ear(b);
            cur = b;
        }
        emit_if_not_straight(prev_[cur], cur, next_[cur], out);
        return out;
    }

private:
    static std::uint32_t index(std::size_t k) { return static_cast<std::uint32_t>(k); }

    // Only the vertices still linked: a removed one's links are stale.
    void refresh_all(std::size_t start, std::size_t remaining) {
        std::size_t k = start;
        for (std::size_t i = 0; i < remaining; ++i, k = next_[k]) {
            ear_[k] = is_ear(k);
        }
    }

    bool is_ear(std::size_t k) const {
        const std::size_t a = prev_[k];
        const std::size_t c = next_[k];
        if (poly_.orient(a, k, c) <= poly_.tolerance) {
            return false;
        }
        const std::vector<glm::dvec2>& p = poly_.points;
        const double slack = -poly_.tolerance;
        for (std::size_t j = next_[c]; j != a; j = next_[j]) {
            if (p[j] == p[a] || p[j] == p[k] || p[j] == p[c]) {
                continue;
            }
            if (poly_.orient(a, k, j) >= slack && poly_.orient(k, c, j) >= slack &&
                poly_.orient(c, a, j) >= slack) {
                return false;
            }
        }
        return true;
    }

    void emit_if_not_straight(std::size_t a, std::size_t b, std::size_t c,
                              std::vector<local_triangle>& out) const {
        if (std::abs(poly_.orient(a, b, c)) > poly_.tolerance) {
            out.push_back({index(a), index(b), index(c)});
        }
    }

    void emit_fan(std::size_t start, std::size_t remaining, std::vector<local_triangle>& out) {
        std::size_t b = next_[start];
        for (std::size_t k = 2; k < remaining; ++k) {
            const std::size_t c = next_[b];
            emit_if_not_straight(start, b, c, out);
            b = c;
        }
    }

    const projected_polygon& poly_;
    std::size_t n_;
    std::vector<std::size_t> prev_;
    std::vector<std::size_t> next_;
    std::vector<char> ear_;
};

} // namespace

bool is_convex_polygon(std::span<const glm::dvec3> polygon, glm::dvec3 normal) {
    if (polygon.size() < 3) {
        return false;
    }
    const projected_polygon poly = project(polygon, normal);
    return !poly.flat && convex(poly);
}

std::vector<local_triangle> triangulate_polygon(std::span<const glm::dvec3> polygon,
                                                glm::dvec3 normal) {
    const std::size_t n = polygon.size();
    if (n < 3) {
        return {};
    }
    if (n == 3) {
        return {{0, 1, 2}};
    }
    const projected_polygon poly = project(polygon, normal);
    if (poly.flat || convex(poly)) {
        return fan(n);
    }
    return ear_clipper(poly).run();
}

} // namespace halfway::renderer
