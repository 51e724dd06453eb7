"""Long signals drawn as what a figure can show of them: their envelope.

A figure 880 pixels wide shows a line of 2 x 10^7 points as the band between its extremes; to
draw it, matplotlib kept several copies of the points (a 2 x 10^7-row run plotted in five lines
took about 3.6 GB beside its 2.1 GB log). The band of min and max over buckets of consecutive
samples looks the same in a few hundred thousand points, chattering included, which every-n-th
sampling would hide or alias.
"""

from __future__ import annotations

import numpy as np

#: Points per line above which a signal is drawn as its envelope: more than a figure shows, and
#: above the 10^5 samples of the paper's runs, which are drawn as they are.
MAX_POINTS = 200_000


def envelope(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` as they are if ``y`` has at most ``max_points`` samples; otherwise, for each of
    ``max_points // 2`` buckets of consecutive samples, the bucket's min of ``y`` at its first
    time and its max at its last: a line through every bucket's full range."""
    n = len(y)
    if n <= max_points:
        return t, y
    per_bucket = -(-n // (max_points // 2))
    starts = np.arange(0, n, per_bucket)
    ends = np.minimum(starts + per_bucket, n) - 1
    times = np.empty(2 * len(starts))
    values = np.empty(2 * len(starts))
    times[0::2], times[1::2] = t[starts], t[ends]
    values[0::2] = np.minimum.reduceat(y, starts)
    values[1::2] = np.maximum.reduceat(y, starts)
    return times, values
