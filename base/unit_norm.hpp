#pragma once
// The unit-norm rule for every quaternion qlift takes in (rotations and coefficients, from an
// array or an archive) and its refusal's wording: one tolerance, one message.

#include <string>

#include "base/errors.hpp"
#include "base/text.hpp"

namespace qlift {

/// Largest accepted | |q| - 1 | of an input quaternion (rotations and coefficients alike).
inline constexpr double unit_tolerance = 1e-3;
/// Smallest norm that renormalizing accepts (below it the direction is noise).
inline constexpr double renormalize_floor = 1e-6;

/// The refusal of a quaternion off unit norm: "<at> has norm <norm> (expected 1 within 0.001;
/// <hint_prefix>renormalize accepts it)" (the hint only for a norm >= renormalize_floor), or,
/// when renormalizing, "<at> has norm <norm> (too small to renormalize)". `at` is "<prefix>
/// quaternion at frame F, joint J"; the option is a piece of the phrase (base/errors.hpp).
/// The refusal of a non-finite component: "non-finite value at <at> (<component> = <value>)",
/// `at` "frame F, joint J" (or "row R, joint J"), component 0..3 for w, x, y, z.
template <class V>
std::string non_finite_refusal(const std::string& at, int component, V value) {
    static constexpr const char* names[] = {"w", "x", "y", "z"};
    return "non-finite value at " + at + " (" + names[component & 3] + " = " + num(value) + ")";
}

inline Phrase off_unit_refusal(const std::string& at, double norm, bool renormalizing, const char* hint_prefix = "") {
    Phrase p(at + " has norm " + num(norm));
    if (renormalizing) return p.add(" (too small to renormalize)");
    p.add(" (expected 1 within " + num(unit_tolerance));
    if (norm >= renormalize_floor) p.add(std::string("; ") + hint_prefix).add(Option::renormalize).add(" accepts it");
    return p.add(")");
}

}  // namespace qlift
