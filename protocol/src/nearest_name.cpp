#include <halfway/protocol/nearest_name.hpp>

#include <algorithm>
#include <vector>

namespace halfway::protocol {

namespace {

char folded(char c) {
    return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
}

} // namespace

std::size_t edit_distance(std::string_view from, std::string_view to) {
    const std::size_t rows = from.size() + 1;
    const std::size_t columns = to.size() + 1;
    // Three rows of the table: the swap looks two rows back.
    std::vector<std::size_t> before(columns), previous(columns), current(columns);
    for (std::size_t j = 0; j < columns; ++j) {
        previous[j] = j;
    }
    for (std::size_t i = 1; i < rows; ++i) {
        current[0] = i;
        for (std::size_t j = 1; j < columns; ++j) {
            const bool same = folded(from[i - 1]) == folded(to[j - 1]);
            current[j] =
                std::min({previous[j] + 1, current[j - 1] + 1, previous[j - 1] + (same ? 0 : 1)});
            if (i > 1 && j > 1 && folded(from[i - 1]) == folded(to[j - 2]) &&
                folded(from[i - 2]) == folded(to[j - 1])) {
                current[j] = std::min(current[j], before[j - 2] + 1);
            }
        }
        std::swap(before, previous);
        std::swap(previous, current);
    }
    return previous[columns - 1];
}

std::size_t suggestion_distance_bound(std::size_t length) {
    if (length <= 4) {
        return 1;
    }
    return length <= 8 ? 2 : 3;
}

std::optional<std::string_view> nearest_name(std::string_view unknown,
                                             std::span<const std::string_view> known) {
    const std::size_t bound = suggestion_distance_bound(unknown.size());
    std::optional<std::string_view> nearest;
    std::size_t nearest_distance = bound + 1;
    bool tied = false;
    for (const auto name : known) {
        const std::size_t distance = edit_distance(unknown, name);
        if (distance < nearest_distance) {
            nearest = name;
            nearest_distance = distance;
            tied = false;
        } else if (distance == nearest_distance && nearest) {
            tied = true;
        }
    }
    if (tied) {
        return std::nullopt;
    }
    return nearest;
}

} // namespace halfway::protocol
