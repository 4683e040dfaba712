"""Scoring and comparison, in four rooms, each importing only the ones before it: ``tables`` (rows, cells, result
files), ``scoring`` (bag or run log -> :class:`RunTrace` -> :class:`RunScore`), ``campaigns`` (comparison, tuning,
studies) and ``paper`` (the paper comparison report)."""
from .scoring.score import RunScore, score_trace
from .scoring.trace import FollowerTrace, RunTrace, trace_from_runlog

__all__ = ['FollowerTrace', 'RunScore', 'RunTrace', 'score_trace', 'trace_from_runlog']
