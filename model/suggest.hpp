// "Did you mean": the nearest of a list of names to a mistyped one, for messages.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace gradcomp {

// Edit distance (Damerau-Levenshtein, optimal string alignment: insertions, deletions,
// substitutions and swaps of neighbours cost 1), ASCII letters compared without case.
std::size_t EditDistance(std::string_view a, std::string_view b);

// The candidate nearest to `word` when it is near enough to be a typo (distance at
// most max(1, length / 3), or `word` a prefix of exactly one candidate), else empty.
// Ties: the first in `candidates`.
std::string Nearest(std::string_view word, const std::vector<std::string>& candidates);

// " (did you mean 'NAME'?)" for Nearest's answer, or "" when there is none.
std::string DidYouMean(std::string_view word, const std::vector<std::string>& candidates);

}  // namespace gradcomp
