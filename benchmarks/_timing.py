"""One timing rule for every benchmark, so the ratios in RESULTS.md are measured alike."""

from __future__ import annotations

import time

import numpy as np


def median_time(fn, repeats=5, warmup=1):
    """Median wall-clock time of ``fn()``, s, and the result of its last call.

    ``warmup`` untimed calls come first (imports, caches, first-call setup); then ``repeats``
    timed calls with ``time.perf_counter``. Use ``warmup=0, repeats=1`` to time a first call
    (setup included) deliberately.
    """
    if repeats < 1 or warmup < 0:
        raise ValueError("repeats must be >= 1 and warmup >= 0")
    result = None
    for _ in range(warmup):
        result = fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), result
