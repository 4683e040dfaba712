"""Shared CLI plumbing: exit codes, one-line errors, progress display."""
from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ['EXIT_BAD_INPUT', 'EXIT_FAILURE', 'EXIT_OK', 'Progress', 'error', 'warning']

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2


def error(message: str, stream: TextIO | None = None) -> None:
    """Print one ``hydrosync: error: ...`` line (newlines folded)."""
    text = ' '.join(str(message).split())
    print(f'hydrosync: error: {text}', file=stream or sys.stderr)


def warning(message: str, stream: TextIO | None = None) -> None:
    """Print one ``hydrosync: warning: ...`` line (newlines folded)."""
    text = ' '.join(str(message).split())
    print(f'hydrosync: warning: {text}', file=stream or sys.stderr)


class Progress:
    """A one-line progress bar on a terminal; silent when the stream is not a terminal."""

    def __init__(self, label: str, stream: TextIO | None = None, enabled: bool | None = None) -> None:
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.label = label
        self.start = time.perf_counter()
        self._last = 0.0

    def __call__(self, done: int, total: int, sim_time: float | None = None) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if done < total and now - self._last < 0.1:
            return
        self._last = now
        frac = done / total if total else 1.0
        width = 30
        bar = '#' * int(frac * width) + '-' * (width - int(frac * width))
        elapsed = now - self.start
        extra = ''
        if sim_time is not None and elapsed > 0:
            extra = f'  t={sim_time:7.2f} s  rtf={sim_time / elapsed:5.2f}'
        self.stream.write(f'\r{self.label} [{bar}] {frac * 100:5.1f}%{extra}')
        if done >= total:
            self.stream.write('\n')
        self.stream.flush()
