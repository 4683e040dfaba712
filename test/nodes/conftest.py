"""Shared pieces of the node tests: short scenarios, isolated distributed runs, bag comparison.

Every test that starts ROS processes uses a fresh ROS domain (``free_domain_id``) with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and stops every process it started
(:class:`~hydro_sync_nodes.nodes.system.ProcessGroup` in a ``finally``), so tests do not see
each other and leave nothing behind. Nothing here assumes ``/dev/shm`` is clean.
"""
from __future__ import annotations

import copy
import subprocess
import warnings
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from hydro_sync_nodes.bag import read_run, write_run
from hydro_sync_nodes.bag.reader import RunData, bag_files, contract_type
from hydro_sync_nodes.bag.scan import scan_mcap
from hydro_sync_nodes.contract import TOPIC_DIAGNOSTICS, split_topic
from hydro_sync_nodes.engine.scenario import Scenario, _load_with_bases, scenario_from_dict
from hydro_sync_nodes.engine.simulate import simulate
from hydro_sync_nodes.nodes.system import RunResult, run_system

with warnings.catch_warnings():  # lark, imported by rosidl_parser behind rclpy's type support, imports sre_parse
    warnings.simplefilter('ignore', DeprecationWarning)
    import lark  # noqa: F401

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / 'config' / 'scenarios'
LEAVES = ('joint_states', 'shared_state', 'command', 'controller_state', 'plant_state', 'plant_internals')


def scenario(file: str, **changes: Any) -> Scenario:
    """A scenario from ``config/scenarios/<file>`` with keys replaced (``a__b`` for nested key ``a.b``)."""
    data = copy.deepcopy(_load_with_bases(SCENARIOS / file))
    for key, value in changes.items():
        parts = key.split('__')
        target = data
        for p in parts[:-1]:
            target = target.setdefault(p, {})
        target[parts[-1]] = value
    return scenario_from_dict(data, f'{file} (test variant)')


def distributed(sc: Scenario, out: Path, *, mode: str = 'lockstep', **kwargs: Any) -> RunResult:
    """One distributed run with test-sized timeouts; every process is stopped before it returns."""
    kwargs.setdefault('startup_timeout', 40.0)
    kwargs.setdefault('stall_timeout', 5.0)
    kwargs.setdefault('timeout', 60.0 + 30.0 * sc.duration)
    result = run_system(sc, out, mode=mode, **kwargs)
    leftovers = subprocess.run(['pgrep', '-f', str(result.run_dir / 'config.yaml')], capture_output=True, text=True)
    assert leftovers.stdout.strip() == '', f'processes left running: {leftovers.stdout}'
    return result


def log_tail(result: RunResult, lines: int = 15) -> str:
    """The end of every node log, for assertion messages."""
    out = [f'ROS_DOMAIN_ID {result.domain_id}, exit codes {result.exit_codes}']
    for log in sorted(result.run_dir.glob('*.log')):
        text = log.read_text(errors='replace').splitlines()[-lines:]
        out.append(f'--- {log.name}\n' + '\n'.join(text))
    return '\n'.join(out)


def offline_bag(sc: Scenario, out: Path) -> Path:
    write_run(simulate(sc), out)
    return out


def topic_counts(bag: Path) -> dict[str, int]:
    """Messages per contract topic of a bag."""
    return {t: int(s.stamps_ns.shape[0]) for t, s in _series(read_run(bag)).items()}


def _series(run: RunData) -> dict[str, Any]:
    out: dict[str, Any] = {'/leader/reference': run.reference}
    for f in run.followers:
        for leaf in LEAVES:
            out[f'/arm_{f.index + 1}/{leaf}'] = getattr(f, leaf)
    return out


def raw_messages(bag: Path, *, allow_truncated: bool = False) -> dict[str, list[tuple[int, bytes]]]:
    """``{topic: [(log time, bytes), ...]}`` of every topic of a bag, in file order."""
    out: dict[str, list[tuple[int, bytes]]] = {}
    for file in bag_files(bag)[0]:
        scan = scan_mcap(file, allow_truncated=allow_truncated)
        for cid, channel in scan.channels.items():
            msgs = scan.messages.get(cid)
            rows = out.setdefault(channel.topic, [])
            if msgs is not None:
                rows.extend(zip(msgs.log_times, (bytes(d) for d in msgs.data)))
    return out


def _other_contract_topics(expected: Path, actual: Path, allow_truncated: bool, prefix_only: bool) -> int:
    """The contract topics outside the step topics (``/viz/arms``) are the same bytes at the same log times;
    beyond the offline topics ``actual`` may hold ``/diagnostics`` (or under its namespace) and ``/clock`` only."""
    a, b = raw_messages(expected), raw_messages(actual, allow_truncated=allow_truncated)
    space = read_run(actual, allow_truncated=allow_truncated).namespace
    mine = {space + t for t in a}
    assert mine <= set(b) and set(b) - mine <= {TOPIC_DIAGNOSTICS, space + TOPIC_DIAGNOSTICS, '/clock'}, \
        sorted(set(b) ^ mine)
    compared = 0
    for topic, rows in a.items():
        if contract_type(topic) is not None:
            continue  # compared field by field above
        assert split_topic(topic) is not None, topic
        got = b[space + topic]
        if prefix_only:
            assert got == rows[:len(got)], topic
        else:
            assert len(got) == len(rows), f'{topic}: {len(got)} messages, expected {len(rows)}'
            assert got == rows, f'{topic}: the messages differ from the offline ones'
        compared += len(got)
    return compared


def assert_same_messages(expected: Path, actual: Path, *, allow_truncated: bool = False,
                         prefix_only: bool = False) -> int:
    """Every contract topic of ``actual`` equals that of ``expected``: stamps, names, values (bit for bit);
    ``/viz/arms`` byte for byte, with the same log times. ``actual`` may be recorded under a namespace and
    holds ``/diagnostics`` besides (status data of the distributed system, not in offline bags).

    With ``prefix_only``, ``actual`` may hold fewer messages per topic (a killed recording): the
    messages it has must equal the first ones of ``expected``. Returns the message count compared.
    """
    a, b = read_run(expected), read_run(actual, allow_truncated=allow_truncated)
    compared = _other_contract_topics(expected, actual, allow_truncated, prefix_only)
    sa, sb = _series(a), _series(b)
    assert sa.keys() == sb.keys()
    for topic, x in sa.items():
        y = sb[topic]
        n = y.stamps_ns.shape[0]
        if prefix_only:
            assert n <= x.stamps_ns.shape[0], topic
        else:
            assert n == x.stamps_ns.shape[0], f'{topic}: {n} messages, expected {x.stamps_ns.shape[0]}'
        compared += n
        for name in x.__dataclass_fields__:
            u, v = getattr(x, name), getattr(y, name)
            if name == 'topic':
                assert v == b.namespace + u, f'{v}: recorded as {u} under namespace {b.namespace!r}'
                continue
            if isinstance(u, np.ndarray):
                if n == 0 and prefix_only:
                    continue
                u = u[:n]
                assert u.shape == v.shape, f'{topic} {name}: shape {v.shape}, expected {u.shape}'
                # exact equality, NaN where the offline engine has NaN; 1e-12 would also pass, exact is asserted
                assert np.array_equal(u, v, equal_nan=u.dtype.kind == 'f'), \
                    f'{topic} {name}: max difference {np.nanmax(np.abs(u - v))}'
            elif not (prefix_only and n == 0):
                assert u == v, f'{topic} {name}: {v!r}, expected {u!r}'
    return compared


@pytest.fixture
def kit() -> SimpleNamespace:
    """The functions of this module (test directories are not packages, so tests get them as a fixture)."""
    return SimpleNamespace(REPO=REPO, scenario=scenario, distributed=distributed, log_tail=log_tail,
                           offline_bag=offline_bag, assert_same_messages=assert_same_messages,
                           topic_counts=topic_counts, raw_messages=raw_messages)
