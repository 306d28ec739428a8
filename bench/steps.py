"""Step detection in a benchmark case's series over commits (bench/history; held to synthetic
series by tests/scripts/history_steps_test.py). Not a program.

A series is a list with one value per commit, oldest first, None where the commit has no value (it
did not build, or lacks the case): gaps are skipped, a step is between two commits that have values.

Instruction counts (count_steps): a change of more than 1% between consecutive values is a step.
Counts are exact (the same build counts the same instructions in every run, to four significant
digits), so any change is the code's, and 1% is what the instruction gate's rounding and the
denoise process's thread hand-over (about 1e-5) never reach.

Timings (time_steps): every value is noisy on a shared machine, and a single commit's run can be
hit by a burst. At each boundary between value i-1 and value i the median of the last k (5)
values before it is compared with the median of the next k from it; the boundary is a step when
the medians' ratio differs from 1 by more than a floor (min_change, default 5%) and by more than
`spread` (3.5) standard deviations of that ratio, estimated from the noise of the 2k values on each side
(the run-to-run log ratios' median absolute value, a robust standard deviation per run, times the
spread of a difference of two medians of k). Why this rule: a median of k moves only when more
than half of its window moves, so one outlier commit (a burst, a slow run) can never make a step,
while a real change of the code moves every later value; judging the change against the noise of
its own stretch of history makes the threshold follow the machine (a busier month needs a bigger
change to be called a step, a quiet one finds smaller ones). A step seen at several neighbouring
boundaries (the windows slide over it) is reported once, at the least-squares change point of
that stretch (the split into two levels that fits it best). Boundaries with fewer than 3 values on a
side are not judged: a step in the last two commits is named once more commits follow.
"""

import math

INSTRUCTION_STEP = 0.01  # a count change above 1% between consecutive commits
WINDOW = 5               # k: values on each side of a boundary
MIN_CHANGE = 0.05        # timings: never a step below a 5% change of the medians
SPREAD = 3.5             # timings: and never within 3.5 standard deviations of the medians' ratio


def _present(series):
    return [(i, v) for i, v in enumerate(series) if v is not None]


def count_steps(series, threshold=INSTRUCTION_STEP):
    """[(index, ratio)]: the indices i (into series) whose value differs from the previous present
    value by more than threshold (relative); ratio = value / previous."""
    pts = _present(series)
    out = []
    for (_, a), (i, b) in zip(pts, pts[1:]):
        if a > 0 and abs(b / a - 1) > threshold:
            out.append((i, b / a))
    return out


def _median(xs):
    s = sorted(xs)
    n = len(s)
    return s[n // 2] if n % 2 else 0.5 * (s[n // 2 - 1] + s[n // 2])


def time_steps(series, k=WINDOW, min_change=MIN_CHANGE, spread=SPREAD):
    """[(index, ratio)]: the indices i (into series) where a step starts, ratio = median after /
    median before, by the rule above. Boundaries with fewer than 3 values on a side (near the two
    ends of the history) are not judged: so few values cannot tell a step from noise."""
    pts = _present(series)
    vals = [v for _, v in pts]
    if any(v <= 0 for v in vals):
        raise ValueError("time_steps needs times > 0")
    logs = [math.log(v) for v in vals]
    flagged = []  # positions in pts
    for j in range(1, len(vals)):
        left, right = vals[max(0, j - k):j], vals[j:j + k]
        if len(left) < 3 or len(right) < 3:
            continue
        # The run-to-run noise of this stretch (2k values on each side): consecutive log ratios,
        # robustly (a step adds one large ratio, a burst two: the median ignores them), as a
        # standard deviation per run.
        near = logs[max(0, j - 2 * k):j + 2 * k]
        sigma = 1.4826 * _median([abs(b - a) for a, b in zip(near, near[1:])]) / math.sqrt(2)
        # The standard deviation of the log ratio of two medians (a median's is 1.2533 times a
        # mean's for Gaussian noise).
        sd = 1.2533 * sigma * math.sqrt(1 / len(left) + 1 / len(right))
        change = math.log(_median(right) / _median(left))
        if abs(change) > max(math.log1p(min_change), spread * sd):
            flagged.append((j, change > 0))
    # A step is seen at several neighbouring boundaries (the windows slide over it): each run of
    # them (within k, one direction) is one step, placed at the split of the run's stretch that
    # fits two levels best (the largest n1 n2 / n (mean1 - mean2)^2 of the log times: the
    # least-squares change point).
    runs = []
    for j, up in flagged:
        if runs and j - runs[-1][-1][0] < k and runs[-1][-1][1] == up:
            runs[-1].append((j, up))
        else:
            runs.append([(j, up)])
    out = []
    for run in runs:
        lo, hi = max(0, run[0][0] - k), min(len(vals), run[-1][0] + k)

        def fit(b):
            a, c = logs[lo:b], logs[b:hi]
            return len(a) * len(c) / (len(a) + len(c)) * (sum(a) / len(a) - sum(c) / len(c)) ** 2

        b = max(range(run[0][0], run[-1][0] + 1), key=fit)
        out.append((b, _median(vals[b:b + k]) / _median(vals[max(0, b - k):b]), 0))
    return [(pts[j][0], ratio) for j, ratio, _ in out]
