"""Scoring of recorded runs: bag or run log -> :class:`RunTrace` -> :class:`RunScore`."""
from .score import RunScore, score_trace
from .trace import FollowerTrace, RunTrace, trace_from_runlog

__all__ = ['FollowerTrace', 'RunScore', 'RunTrace', 'score_trace', 'trace_from_runlog']
