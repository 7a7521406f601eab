#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <string_view>

namespace halfway::protocol {

// The optimal string alignment distance (Damerau-Levenshtein without repeated edits of one
// substring): insertions, deletions, substitutions and swaps of two adjacent characters each
// cost 1. ASCII letters compare case-insensitively, so "Lights" is 0 from "lights".
std::size_t edit_distance(std::string_view from, std::string_view to);

// The most edits a name of this many characters may be from a known one and still be offered
// as "did you mean": 1 up to 4 characters, 2 up to 8, 3 beyond. A third of the name, rounded
// up, or so: one slip in a short name, a transposition plus a slip in a longer one, never a
// different word ("box" is 3 from "cone", which is not a typo of it).
std::size_t suggestion_distance_bound(std::size_t length);

// The known name nearest to `unknown`, when it is within suggestion_distance_bound of the
// unknown name's length and no other known name is as near (a tie suggests nothing rather
// than one of two guesses).
std::optional<std::string_view> nearest_name(std::string_view unknown,
                                             std::span<const std::string_view> known);

} // namespace halfway::protocol
