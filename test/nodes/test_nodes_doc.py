"""interfaces_doc/nodes.md holds exactly the endpoint, QoS and parameter tables of the code."""
from __future__ import annotations

import re
from pathlib import Path

from hydro_sync_nodes.contract import TOPIC_DIAGNOSTICS, relative, run_topics
from hydro_sync_nodes.core.graph import preset
from hydro_sync_nodes.nodes import doc_tables, graph_spec, params, qos

DOC = Path(__file__).resolve().parents[2] / 'interfaces_doc' / 'nodes.md'


def _section(name: str) -> str:
    text = DOC.read_text()
    return text.split(f'<!-- {name}:begin -->')[1].split(f'<!-- {name}:end -->')[0].strip()


def test_tables_match_the_declarations_the_nodes_use():
    for name, render in doc_tables.TABLES.items():
        assert _section(name) == render(), f'{name} table of nodes.md is stale; run python -m hydro_sync_nodes.nodes.doc_tables'


def test_every_node_and_metadata_key_is_documented():
    text = DOC.read_text()
    for kind in graph_spec.KINDS:
        assert re.search(rf'^### `{kind}(_<i>)?`', text, flags=re.M), kind
        assert f'hydrosync_{kind}' in text
    for key in ('`status`', '`mode`', '`run_stats`', '`faults`'):
        assert key in text


def test_every_profile_and_parameter_is_used():
    used = {d.qos for d in graph_spec.DECLARATIONS}
    assert used == set(qos.PROFILES)
    assert {p.name for p in params.PARAMETERS} >= {'scenario', 'mode', 'follower', 'out'}


def test_the_recorder_subscribes_every_recorded_topic_and_someone_publishes_each():
    topo = preset('chain', 4, 'first')
    system = graph_spec.system_endpoints(topo)
    recorded = {e.topic for e in system['recorder'] if e.direction == 'sub' and e.qos == 'record'}
    assert recorded == {relative(t) for t in run_topics(4)}  # relative names: a namespace moves them all
    published = {e.topic for eps in system.values() for e in eps if e.direction == 'pub'}
    assert recorded <= published
    # every node publishes diagnostics; the recorder waits for each of them before it is ready
    diagnostics = relative(TOPIC_DIAGNOSTICS)
    assert {name for name, eps in system.items() if any(e.topic == diagnostics and e.direction == 'pub'
                                                        for e in eps)} == set(system)
    assert graph_spec.expected_matches(topo, 'recorder')[('sub', diagnostics)] == len(system)


def test_expected_matches_follow_the_graph():
    topo = preset('chain', 3, 'first')
    # follower 2 (middle of the chain) hears 1 and 3; its shared state goes to 1, 3 and the recorder
    m = graph_spec.expected_matches(topo, 'follower_2')
    assert m[('pub', 'arm_2/shared_state')] == 3
    assert m[('sub', 'arm_1/shared_state')] == 1 and m[('sub', 'arm_3/shared_state')] == 1
    assert ('sub', 'leader/reference') not in m
    m1 = graph_spec.expected_matches(topo, 'follower_1')
    assert m1[('pub', 'arm_1/shared_state')] == 2 and ('sub', 'leader/reference') in m1
    # the reference reaches the pinned follower and the recorder; clock only the leader (no node uses sim time)
    assert graph_spec.expected_matches(topo, 'leader')[('pub', 'leader/reference')] == 2
    assert graph_spec.expected_matches(topo, 'plant')[('pub', 'clock')] == 1
    assert graph_spec.expected_matches(topo, 'plant')[('pub', 'viz/arms')] == 1  # the recorder


def test_peek_parameter_reads_ros_args():
    argv = ['prog', '--ros-args', '-p', 'scenario:=/x.yaml', '--param', 'follower:=3', '-r', '__node:=f']
    assert params.peek_parameter(argv, 'follower') == '3'
    assert params.peek_parameter(['prog', '-p', 'follower:=3'], 'follower') is None
    assert params.peek_parameter(None, 'follower') is None


def test_stream_deadline_depends_on_mode():
    assert qos.profile('stream', 'lockstep', 0.001).deadline is None
    assert qos.profile('stream', 'realtime', 0.001).deadline == qos.MIN_DEADLINE * 2
    assert qos.profile('stream', 'realtime', 0.01).deadline == qos.DEADLINE_PERIODS * 0.01
    assert qos.profile('record', 'realtime', 0.001).deadline is None
