"""A picklable CPU-bound task for the executor tests (spawned workers import it by name)."""
from __future__ import annotations

import time


def burn(seconds: float) -> float:
    """Spin for ``seconds`` of this process's CPU time; returns what it used."""
    t0 = time.process_time()
    x = 0
    while time.process_time() - t0 < seconds:
        x += 1
    return time.process_time() - t0
