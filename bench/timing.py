# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Timing helpers of the benchmarks: interleaved repeats, best-of-N and median.

Every candidate and its baseline are timed in the same run, round-robin (A, B, A, B, ...), so slow
drifts of a shared machine hit both alike. Garbage collection is off while a call is timed (as in
:mod:`timeit`). The figures judged against the targets are the best of N (the least disturbed run,
``timeit``'s advice); the median is printed beside it to show the spread.
"""

import gc
import statistics
import time
from dataclasses import dataclass


@dataclass(frozen=True)
class Timing:
    """Wall times [s] of ``repeat`` runs of one call that processes ``items`` items."""

    times: tuple
    items: int

    @property
    def best(self):
        """Shortest time of the repeats [s]."""
        return min(self.times)

    @property
    def median(self):
        """Median time of the repeats [s]."""
        return statistics.median(self.times)

    @property
    def best_per_item(self):
        """Shortest time per item [s]."""
        return self.best / self.items

    @property
    def median_per_item(self):
        """Median time per item [s]."""
        return self.median / self.items

    def as_dict(self, scale=1.0, unit='s'):
        """Per-item figures, multiplied by ``scale`` (e.g. 1e6 for microseconds)."""
        return {'items': self.items, 'repeat': len(self.times), 'unit': f'{unit} per item',
                'best': self.best_per_item * scale, 'median': self.median_per_item * scale,
                'all_s': list(self.times)}


def time_once(fn):
    """Wall time [s] of one ``fn()`` call, garbage collection disabled."""
    enabled = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        t0 = time.perf_counter()
        fn()
        return time.perf_counter() - t0
    finally:
        if enabled:
            gc.enable()


def compare(cases, repeat):
    """Time several calls round-robin.

    :param cases: ``{name: (fn, items)}``; each ``fn`` is called once untimed first (warm-up:
        numba compilation, caches), then ``repeat`` timed rounds.
    :returns: ``{name: Timing}``.
    """
    for fn, _ in cases.values():
        fn()
    times = {name: [] for name in cases}
    for _ in range(repeat):
        for name, (fn, _) in cases.items():
            times[name].append(time_once(fn))
    return {name: Timing(tuple(times[name]), items) for name, (_, items) in cases.items()}
