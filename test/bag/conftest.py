"""Fixtures of the bag tests: the typestore, small hand-built run logs, and a guard against hangs."""
from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest

from hydro_sync_nodes.bag import jazzy_typestore
from hydro_sync_nodes.engine.runlog import FollowerLog, RunLog


def make_runlog(
    n_followers: int = 2,
    steps: int = 50,
    *,
    dt_ns: int = 1_000_000,
    joints: tuple[str, ...] = ('boom', 'stick'),
    seed: int = 0,
) -> RunLog:
    """A run log of random values laid out as the engine lays it out.

    Follower i has ``2 + i`` diagnostics, ``len(joints) + 3 * i`` internals, ``i`` inputs per
    joint-ish (at least one) and, for odd i, measured extra states; the shared acceleration is NaN
    at step 0 and some other values are NaN, +-inf or -0.0.
    """
    rng = np.random.default_rng(seed)
    nj = len(joints)
    t = np.arange(steps, dtype=np.int64) * dt_ns / 1e9

    def r(width: int) -> np.ndarray:
        return rng.normal(size=(steps, width))

    followers = []
    for i in range(n_followers):
        n_diag, n_in = 2 + i, 1 + i
        extra = tuple(f'p{c}/{j}' for c in (1, 2) for j in joints) if i % 2 else ()
        internal = tuple(f'disturbance/{j}' for j in joints) + tuple(f'q{c}' for c in range(3 * i))
        diagnostics, command = r(n_diag), r(n_in)
        if steps > 1:
            diagnostics[steps // 2, 0] = np.nan
            diagnostics[steps // 3, -1] = np.inf
            command[1, 0] = -0.0
        followers.append(FollowerLog(
            joint_names=joints,
            input_names=tuple(f'valve/{k}' for k in range(n_in)),
            diagnostic_names=tuple(f'd{k}' for k in range(n_diag)),
            internal_names=internal,
            extra_names=extra,
            measured_position=r(nj),
            measured_velocity=r(nj),
            measured_extra=r(len(extra)) * 1e6,
            command=command,
            diagnostics=diagnostics,
            true_position=r(nj),
            true_velocity=r(nj),
            applied_input=np.clip(command, -0.5, 0.5),
            internals=r(len(internal)),
        ))
    return RunLog(
        t=t,
        dt=dt_ns / 1e9,
        leader_joint_names=joints,
        reference_position=r(nj),
        reference_velocity=r(nj),
        reference_acceleration=r(nj),
        followers=followers,
        metadata={'contract_version': '1', 'engine': 'offline', 'config_yaml': 'dt: 0.001\nseed: 3\n',
                  'versions': '{"hydro_sync_nodes": "0.1.0"}'},
    )


@pytest.fixture(scope='session')
def typestore():
    return jazzy_typestore()


@pytest.fixture
def runlog() -> RunLog:
    return make_runlog()


@pytest.fixture
def make_log():
    """The :func:`make_runlog` factory, for tests that need other sizes."""
    return make_runlog


@contextmanager
def hang_guard(seconds: float) -> Iterator[None]:
    """Fail (TimeoutError) instead of hanging when the block takes longer than ``seconds``."""
    def expire(signum, frame):
        msg = f'took longer than {seconds} s'
        raise TimeoutError(msg)

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@pytest.fixture(name='hang_guard')
def hang_guard_fixture():
    """The :func:`hang_guard` context manager."""
    return hang_guard
