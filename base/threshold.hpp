#pragma once
// Threshold denoising's modes and rules (engine/denoise/denoise.hpp), and their names as the command line
// and the Python module spell them. Public (engine/api/qlift.hpp uses them).

#include <cstddef>
#include <optional>
#include <string_view>

namespace qlift {

/// hard: a detail whose rotation angle is below tau becomes the identity; soft: every detail's
/// angle is shrunk by tau (and those below become the identity).
enum class ThresholdMode { hard, soft };
/// How tau is chosen per joint and level: fixed (given), universal (VisuShrink), sure (Stein's
/// unbiased risk estimate), bayes (BayesShrink).
enum class ThresholdRule { fixed, universal, sure, bayes };

/// The automatic denoiser's cycle spinning (chosen by bench/quality and the speed target,
/// docs/method.md "Why this default"): the default of every entry point (the CLI, the C++ API's
/// options, the Python module). One shift in the interior (a second one is a second trip of every
/// window through memory for a few percent less error), more at the ends (below).
inline constexpr int automatic_shifts = 1;
/// ... and its shifts at the clip's first and last frames (engine/denoise/denoise.hpp, ThresholdOptions::end_shifts):
/// the ends, where one-sided estimates vary most with the shift, average more of them.
inline constexpr int automatic_end_shifts = 4;

constexpr std::string_view threshold_mode_name(ThresholdMode m) noexcept { return m == ThresholdMode::hard ? "hard" : "soft"; }
constexpr std::string_view threshold_rule_name(ThresholdRule r) noexcept {
    switch (r) {
    case ThresholdRule::fixed: return "fixed";
    case ThresholdRule::universal: return "universal";
    case ThresholdRule::sure: return "sure";
    case ThresholdRule::bayes: return "bayes";
    }
    return "?";
}
constexpr std::optional<ThresholdMode> parse_threshold_mode(std::string_view s) noexcept {
    for (ThresholdMode m : {ThresholdMode::hard, ThresholdMode::soft})
        if (s == threshold_mode_name(m)) return m;
    return std::nullopt;
}
/// universal, sure or bayes (fixed is chosen by giving a threshold, not by name).
constexpr std::optional<ThresholdRule> parse_threshold_rule(std::string_view s) noexcept {
    for (ThresholdRule r : {ThresholdRule::universal, ThresholdRule::sure, ThresholdRule::bayes})
        if (s == threshold_rule_name(r)) return r;
    return std::nullopt;
}

/// Capture faults before the threshold denoiser (engine/denoise/faults.hpp): off; detect (found and
/// reported, nothing changed); repair (found, reported and replaced by their neighbours' curve).
enum class FaultMode { off, detect, repair };
/// One fault found: joint (lane), frames [first, last] (inclusive), the largest rotation between an
/// input frame and its repair (radians; in detect mode, the repair that would be written).
struct FaultRepair {
    std::size_t joint = 0, first = 0, last = 0;
    double angle = 0;
};

constexpr std::string_view fault_mode_name(FaultMode m) noexcept {
    return m == FaultMode::off ? "off" : m == FaultMode::detect ? "detect" : "repair";
}
constexpr std::optional<FaultMode> parse_fault_mode(std::string_view s) noexcept {
    for (FaultMode m : {FaultMode::off, FaultMode::detect, FaultMode::repair})
        if (s == fault_mode_name(m)) return m;
    return std::nullopt;
}

}  // namespace qlift
