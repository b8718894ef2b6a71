"""Timing a call as `timeit` advises: the fastest of several timed blocks."""
from __future__ import annotations

import math
import time
from collections.abc import Callable


def fastest_per_call(fn: Callable[[], object], calls: int, blocks: int) -> float:
    """Seconds per call of `fn`: after one warm-up call, the fastest of `blocks` timed blocks of
    `calls` calls each, since on a shared machine a slower block times the other processes."""
    fn()
    best = math.inf
    for _ in range(blocks):
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - t) / calls)
    return best
