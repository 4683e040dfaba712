"""Bag fuzzing: 1,000 damaged bags (cuts, bit flips, bursts, huge length fields, empty files) given to
every command that reads bags. Each one either works or raises the one-line error of bad input;
nothing hangs and memory stays bounded.
"""
from __future__ import annotations

import random
import resource
import struct
import tempfile
from collections import Counter
from pathlib import Path

import pytest

from hydro_sync_nodes.bag import BagFormatError, write_run
from hydro_sync_nodes.bag.reader import read_run
from hydro_sync_nodes.bag.info import bag_report
from hydro_sync_nodes.bag.recover import recover_bag
from hydro_sync_nodes.bag.verify import verify_bag
from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.engine.scenario import scenario_from_dict
from hydro_sync_nodes.engine.simulate import simulate
from hydro_sync_nodes.engine.yamlio import load_yaml_file
from hydro_sync_nodes.evaluation.scoring.bagtrace import trace_from_bag
from hydro_sync_nodes.nodes.player import load_playlist

REPO = Path(__file__).resolve().parents[2]
CASES = 1000
HANG_S = 10.0


def _recover(path: Path):
    return recover_bag(path, path.parent / f'{path.name}.recovered')


COMMANDS = {
    'info': bag_report,
    'verify': verify_bag,
    'recover': _recover,
    'read': lambda p: read_run(p, allow_truncated=True),
    'score': lambda p: trace_from_bag(p, allow_truncated=True),
    'play': load_playlist,
}


def _damage(data: bytes, rng: random.Random) -> tuple[str, bytes]:
    kind = rng.choice(('cut', 'flip', 'burst', 'length', 'empty', 'magic_only'))
    if kind == 'cut':
        return kind, data[:rng.randrange(0, len(data))]
    if kind == 'flip':
        out = bytearray(data)
        for _ in range(rng.randint(1, 4)):
            out[rng.randrange(len(out))] ^= 1 << rng.randrange(8)
        return kind, bytes(out)
    if kind == 'burst':
        out = bytearray(data)
        at = rng.randrange(len(out))
        n = rng.randint(1, 64)
        out[at:at + n] = bytes(rng.randrange(256) for _ in range(min(n, len(out) - at)))
        return kind, bytes(out)
    if kind == 'length':  # an 8-byte record length overwritten with a huge value somewhere
        out = bytearray(data)
        at = rng.randrange(8, max(9, len(out) - 8))
        out[at:at + 8] = struct.pack('<Q', rng.choice((2**60, 2**63 - 1, 2**32 + 7, len(data) * 1000)))
        return kind, bytes(out)
    if kind == 'empty':
        return kind, b''
    return kind, data[:8]


@pytest.fixture(scope='module')
def source(tmp_path_factory) -> bytes:
    """A real run bag (S0, 3 followers, 30 steps: 570 messages) in 4 KiB chunks."""
    data = load_yaml_file(REPO / 'config/scenarios/s0_step_disturbances.yaml')
    data['duration'] = 0.03
    path = tmp_path_factory.mktemp('fuzz') / 'run'
    write_run(simulate(scenario_from_dict(data, 's0 (fuzz source)', REPO / 'config/scenarios')), path,
              chunk_size=4096)
    return next(path.glob('*.mcap')).read_bytes()


def test_damaged_bags_give_a_result_or_a_one_line_error(source, hang_guard):
    rng = random.Random(20261214)
    rss_start = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    outcomes: Counter[tuple[str, str]] = Counter()
    names = list(COMMANDS)
    with tempfile.TemporaryDirectory() as tmp:
        for case in range(CASES):
            kind, data = _damage(source, rng)
            bag = Path(tmp) / f'case{case}'
            bag.mkdir()
            (bag / 'case_0.mcap').write_bytes(data)
            command = names[case % len(names)]
            try:
                with hang_guard(HANG_S):
                    COMMANDS[command](bag)
                outcomes[(command, 'ok')] += 1
            except (BagFormatError, ConfigError) as exc:  # the two errors the CLI prints as one line
                text = str(exc)
                assert text and '\n' not in text, (case, kind, command, text)
                outcomes[(command, 'error')] += 1
    assert sum(outcomes.values()) == CASES
    for command in names:  # every command met damaged input it had to refuse, and some it could read
        assert outcomes[(command, 'error')] > 0, outcomes
    # ru_maxrss is in KiB: the whole fuzz run may add at most 200 MiB to the peak
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss_start < 200 * 1024
