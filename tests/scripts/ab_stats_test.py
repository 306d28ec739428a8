#!/usr/bin/python3
"""ctest of bench/ab's statistics on synthetic timings (seeded; nothing timed, nothing built).

The rules, each checked over many simulated trials of 10 rounds:
  - two equal builds (same distribution) give "no significant change" in at least 93% of
    trials (95% expected; 2,000 trials put 93% four standard errors below it), also while the machine's speed drifts by 40% over the rounds and
    a run now and then is hit by a burst of interference;
  - B slowed by 5% is "slower" in at least 90% of trials at 1% noise per run;
  - with 20 equal cases at once, a trial in which every case is "no significant change"
    happens in at least 90% of trials (Holm's correction: family-wise 5%);
  - the 95% interval covers the true ratio in 93-97% of trials.
Breaking a rule on purpose (unpaired analysis, a normal quantile instead of t, no Holm
correction) makes one of these checks fail: see docs/benchmarks.md (A/B runs).

    tests/scripts/ab_stats_test.py
"""

import importlib.machinery
import importlib.util
import math
import os
import random
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def load_ab():
    loader = importlib.machinery.SourceFileLoader("bench_ab", os.path.join(ROOT, "bench", "ab"))
    spec = importlib.util.spec_from_loader("bench_ab", loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


failures = []


def check(what, ok, detail):
    print(("ok    " if ok else "FAIL  ") + what + f"  ({detail})")
    if not ok:
        failures.append(what)


def rounds(rng, n, shift, noise, drift=0.0, burst=0.0):
    """n rounds of (a, b) seconds: a common machine speed per round (drifting linearly by `drift`
    over the rounds, as a host's memory speed does), lognormal noise per run, and with
    probability `burst` a run slowed by 30% (a neighbour's burst)."""
    a, b = [], []
    for r in range(n):
        speed = 1.0 + drift * r / max(n - 1, 1)
        for out, factor in ((a, 1.0), (b, shift)):
            t = speed * factor * math.exp(rng.gauss(0, noise))
            if rng.random() < burst:
                t *= 1.3
            out.append(t)
    return a, b


def main():
    try:
        import scipy  # noqa: F401
    except ImportError:
        print("skipped: no scipy (Debian: python3-scipy)")
        return 77
    ab = load_ab()
    rng = random.Random(20261225)
    trials, n = 2000, 10

    clean = sum(ab.verdicts({"c": rounds(rng, n, 1.0, 0.02)})["c"]["verdict"] == "no significant change"
                for _ in range(trials))
    check("equal builds: no significant change in >= 93% of trials", clean >= 0.93 * trials, f"{clean}/{trials}")

    clean = sum(ab.verdicts({"c": rounds(rng, n, 1.0, 0.02, drift=0.4, burst=0.05)})["c"]["verdict"]
                == "no significant change" for _ in range(trials))
    check("equal builds, 40% drift and bursts: no significant change in >= 93%", clean >= 0.93 * trials,
          f"{clean}/{trials}")

    slower = sum(ab.verdicts({"c": rounds(rng, n, 1.05, 0.01, drift=0.4)})["c"]["verdict"] == "slower"
                 for _ in range(trials))
    check("5% slower, 1% noise, 40% drift: slower in >= 90% of trials", slower >= 0.9 * trials, f"{slower}/{trials}")

    faster = sum(ab.verdicts({"c": rounds(rng, n, 0.95, 0.01)})["c"]["verdict"] == "faster" for _ in range(trials))
    check("5% faster: faster in >= 90% of trials", faster >= 0.9 * trials, f"{faster}/{trials}")

    all_clean = 0
    for _ in range(200):
        v = ab.verdicts({f"c{i}": rounds(rng, n, 1.0, 0.02) for i in range(20)})
        all_clean += all(x["verdict"] == "no significant change" for x in v.values())
    check("20 equal cases: every one unchanged in >= 90% of trials (Holm)", all_clean >= 0.9 * 200,
          f"{all_clean}/200")

    covered = 0
    for _ in range(trials):
        r = ab.paired_log_ratio(*rounds(rng, n, 1.05, 0.02))
        covered += r[1] <= 1.05 <= r[2]
    check("the 95% interval covers the true ratio in 93-97% of trials", 0.93 * trials <= covered <= 0.97 * trials,
          f"{covered}/{trials}")

    ratio, low, high, p = ab.paired_log_ratio([1.0, 2.0, 4.0], [1.1, 2.2, 4.4])
    check("a constant 10% ratio: exactly 1.1, zero-width interval, p = 0",
          abs(ratio - 1.1) < 1e-12 and abs(low - 1.1) < 1e-12 and abs(high - 1.1) < 1e-12 and p == 0.0,
          f"{ratio}, [{low}, {high}], p {p}")
    check("Holm: rejects in order, stops at the first p above its level",
          ab.holm([0.001, 0.04, 0.012, 0.5]) == [True, False, True, False], str(ab.holm([0.001, 0.04, 0.012, 0.5])))

    print(f"\n{len(failures)} failed" if failures else "\nall passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
