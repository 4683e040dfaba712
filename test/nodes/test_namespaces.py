"""Two systems under /cell_a and /cell_b in ONE ROS domain at the same time: no cross-talk, each bag its own.

One run through the library (``run_system(namespace='/cell_a')``), the other at the same moment
through the command line (``hydrosync run --namespace /cell_b --compression lz4``), with different
controllers and seeds: a single message of one system reaching the other would break the
bit-for-bit equality with each one's offline bag. The bags also hold the ``/viz/arms`` markers
under their namespace, and the ``/diagnostics`` of their own nodes only: both runs publish them on
the absolute ``/diagnostics`` (``global_topics`` absolute), told apart by the status names.
"""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from hydro_sync_nodes.bag import read_run
from hydro_sync_nodes.bag.scan import scan_mcap
from hydro_sync_nodes.bag.verify import verify_bag
from hydro_sync_nodes.contract import TOPIC_DIAGNOSTICS, TOPIC_VIZ
from hydro_sync_nodes.engine.scenario import load_scenario
from hydro_sync_nodes.nodes import graph_spec
from hydro_sync_nodes.nodes.system import free_domain_id

REPO = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location('_foxglove_tools', REPO / 'test' / 'bag' / 'foxglove' / 'tools.py')
foxglove = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(foxglove)
_kit_spec = importlib.util.spec_from_file_location('_nodes_conftest', Path(__file__).with_name('conftest.py'))
nodes_kit = importlib.util.module_from_spec(_kit_spec)
_kit_spec.loader.exec_module(nodes_kit)


@pytest.fixture(scope='module')
def pair(tmp_path_factory):
    distributed, scenario = nodes_kit.distributed, nodes_kit.scenario
    tmp = tmp_path_factory.mktemp('namespaces')
    domain = free_domain_id()
    sc_a = scenario('s0_step_disturbances.yaml', duration=0.3, controller={'name': 'ftsmc'})
    sc_b = scenario('s0_step_disturbances.yaml', duration=0.3, controller={'name': 'pid'}, seed=7)
    config_b = tmp / 'b.yaml'
    config_b.write_text(sc_b.resolved_yaml())
    out: dict = {}

    def run_a() -> None:
        try:
            out['a'] = distributed(sc_a, tmp / 'a', namespace='/cell_a', domain_id=domain)
        except BaseException as exc:  # noqa: BLE001 - reported below
            out['a_error'] = exc

    thread = threading.Thread(target=run_a)
    thread.start()
    proc = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'run', str(config_b), '--out',
                           str(tmp / 'b'), '--namespace', 'cell_b', '--compression', 'lz4', '--domain-id', str(domain),
                           '--stall-timeout', '5', '--timeout', '120'], capture_output=True, text=True, timeout=180)
    thread.join(timeout=180)
    assert 'a_error' not in out, out.get('a_error')
    return {'tmp': tmp, 'domain': domain, 'a': out['a'], 'sc_a': sc_a, 'b': tmp / 'b', 'proc_b': proc,
            'sc_b': load_scenario(tmp / 'b.run' / 'config.yaml')}


def test_two_namespaced_systems_share_a_domain_without_cross_talk(kit, pair):
    a, proc = pair['a'], pair['proc_b']
    assert a.ok and a.domain_id == pair['domain'], f'{a.status}\n{kit.log_tail(a)}'
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f'lockstep on ROS domain {pair["domain"]} under namespace /cell_b; status: completed' in proc.stdout
    for bag, sc, ns in ((a.bag, pair['sc_a'], '/cell_a'), (pair['b'], pair['sc_b'], '/cell_b')):
        run = read_run(bag)
        assert run.namespace == ns and run.followers[0].command.topic == f'{ns}/arm_1/command'
        outside = [t for t in kit.raw_messages(bag) if not t.startswith(ns + '/')]
        assert outside == [TOPIC_DIAGNOSTICS], outside  # the one topic outside the namespace
        offline = kit.offline_bag(sc, pair['tmp'] / f'{ns[1:]}_offline')
        kit.assert_same_messages(offline, bag)  # bit for bit, the markers byte for byte
        check = verify_bag(bag)
        assert check.ok, [p.text for p in check.problems]
    assert read_run(a.bag).metadata['controller'] == 'ftsmc' and read_run(pair['b']).metadata['controller'] == 'pid'
    assert scan_mcap(next(pair['b'].glob('*.mcap'))).chunks > 0 and json.loads(subprocess.run(
        [sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'bag', 'info', str(pair['b']), '--json'],
        capture_output=True, text=True, check=True).stdout)['hydro_sync']['mode'] == 'lockstep'
    with next(pair['b'].glob('*.mcap')).open('rb') as fh:  # --compression reached the recorder
        from mcap.reader import make_reader

        assert {c.compression for c in make_reader(fh).get_summary().chunk_indexes} == {'lz4'}
    score = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'score', str(a.bag)],
                           capture_output=True, text=True, timeout=120)
    assert score.returncode == 0 and 'S0 / ftsmc' in score.stdout, score.stderr


def test_every_node_reports_its_diagnostics_into_its_own_bag(kit, pair):
    typestore = __import__('hydro_sync_nodes.bag.typestore', fromlist=['jazzy_typestore']).jazzy_typestore()
    for bag, sc, ns in ((pair['a'].bag, pair['sc_a'], '/cell_a'), (pair['b'], pair['sc_b'], '/cell_b')):
        rows = kit.raw_messages(bag)[TOPIC_DIAGNOSTICS]  # both runs publish there: the names tell them apart
        statuses = [typestore.deserialize_cdr(data, 'diagnostic_msgs/msg/DiagnosticArray').status[0]
                    for _, data in rows]
        names = {s.name for s in statuses}
        assert names == {f'{ns[1:]}/{n}' for n in graph_spec.node_names(sc.n_followers)}, names
        times = [t for t, _ in rows]
        assert times == sorted(times) and max(times) <= (sc.n_steps - 1) * sc.dt_ns  # in the run's timeline
        last = {s.name: s for s in statuses}
        plant = last[f'{ns[1:]}/plant']
        assert plant.level == 0 and plant.message == 'completed' and plant.hardware_id.startswith('arms 1-3')
        values = {kv.key: kv.value for kv in plant.values}
        assert values['state'] == 'completed' and int(values['steps']) == sc.n_steps
        follower = last[f'{ns[1:]}/follower_2']
        assert follower.hardware_id == 'arm_2' and {kv.key for kv in follower.values} >= {'step', 'neighbour_substituted'}
        assert all(s.level in (0, 3) for s in statuses)  # OK, or STALE while starting
        viz = kit.raw_messages(bag)[ns + TOPIC_VIZ]
        assert len(viz) == 10 and viz[0][0] == 0


def test_foxglove_reads_the_namespaced_bags(pair):
    reason = foxglove.unavailable()
    if reason:
        pytest.skip(reason)
    for bag, ns, compression in ((pair['a'].bag, '/cell_a', 'zstd'), (pair['b'], '/cell_b', 'lz4')):
        got = foxglove.decode(bag, [TOPIC_DIAGNOSTICS, ns + TOPIC_VIZ], limit=3)
        assert got['compression'] == [compression]
        assert all(t.startswith(ns) or t == TOPIC_DIAGNOSTICS for t in got['topics'])
        status = got['messages'][TOPIC_DIAGNOSTICS][0]['message']['status'][0]
        assert status['name'].startswith(ns[1:] + '/') and status['level'] in (0, 3)
        markers = got['messages'][ns + TOPIC_VIZ][0]['message']['markers']
        assert [m['ns'] for m in markers[::4]] == ['arm_1', 'arm_2', 'arm_3']
