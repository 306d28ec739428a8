#!/usr/bin/python3
"""ctest of bench/history's step detector (bench/steps.py) on synthetic series (seeded; nothing
built, nothing timed):

  - instruction counts: a 1.5% change is a step at its commit, a 0.5% one is not, gaps are skipped
    (a step across a gap is named at the commit after it);
  - timings (20 commits): a 15% step in 2% Gaussian noise is found once, at its commit, in at
    least 196 of 200 seeded series, slowdowns and speed-ups alike; of 200 series of pure 2% noise,
    each with one commit's run 40% slow (a burst), at most 1 shows a step; pure 8% noise (a busier
    machine) shows none in at least 95 of 100; a 10% step in 0.5% noise is found at its commit
    every time; gaps (None) are skipped.

Breaking the rule on purpose makes a check fail: means instead of medians flag the bursts; a
threshold not scaled by the stretch's noise (the 5% floor alone) flags the noisy history; a
step placed at the first boundary that crosses the threshold instead of the least-squares split
is misplaced. See docs/benchmarks.md (History).

    tests/scripts/history_steps_test.py
"""

import os
import random
import sys

sys.dont_write_bytecode = True
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(HERE)), "bench"))
import steps  # noqa: E402

failures = []


def check(ok, what):
    if not ok:
        failures.append(what)
        print("FAIL: " + what)


def noisy(n, sigma, rng, at=None, ratio=1.0, base=1e-3):
    return [base * (ratio if at is not None and i >= at else 1.0) * (1 + rng.gauss(0, sigma)) for i in range(n)]


# ---- instruction counts --------------------------------------------------------------------------
counts = [100.0] * 5 + [101.5] * 5 + [101.9] * 5
check([i for i, _ in steps.count_steps(counts)] == [5], f"count step of 1.5% at 5, 0.4% none: {steps.count_steps(counts)}")
gapped = [100.0, 100.0, None, None, 98.0, 98.0]
check([i for i, _ in steps.count_steps(gapped)] == [4], f"count step across a gap named at 4: {steps.count_steps(gapped)}")
check(steps.count_steps([100.0, 100.5, 100.2, 100.9]) == [], "sub-1% changes are no count step")

# ---- timings -------------------------------------------------------------------------------------
rng = random.Random(29)
placed = 0
for trial in range(200):
    at = rng.randrange(4, 16)
    ratio = 1.15 if trial % 2 == 0 else 1 / 1.15
    placed += [i for i, _ in steps.time_steps(noisy(20, 0.02, rng, at, ratio))] == [at]
check(placed >= 196, f"15% steps in 2% noise found once, at their commit: {placed} of 200 (at least 196)")

flagged = 0
for trial in range(200):
    s = noisy(20, 0.02, rng)
    s[rng.randrange(20)] *= 1.4  # one burst
    flagged += bool(steps.time_steps(s))
check(flagged <= 1, f"pure 2% noise with one 40% burst: {flagged} of 200 series flagged (at most 1)")

loud = sum(bool(steps.time_steps(noisy(20, 0.08, rng))) for _ in range(100))
quiet = sum([i for i, _ in steps.time_steps(noisy(20, 0.005, rng, 10, 1.10))] == [10] for _ in range(100))
check(loud <= 5, f"8% noise, no change (the threshold follows the spread): {loud} of 100 flagged (at most 5)")
check(quiet == 100, f"0.5% noise shows a 10% change at its commit: {quiet} of 100")

g = noisy(14, 0.01, rng, 7, 1.2)
g[3] = g[8] = None
check([i for i, _ in steps.time_steps(g)] == [7], f"gaps skipped, the step at 7: {steps.time_steps(g)}")
check(steps.time_steps([1.0, 2.0]) == [], "two values: nothing judged")

if failures:
    print(f"{len(failures)} check(s) failed")
    sys.exit(1)
print("history steps: all checks passed")
