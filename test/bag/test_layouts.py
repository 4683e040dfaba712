"""Foxglove and PlotJuggler layouts (bag/layouts.py, config/layouts/): what they plot exists in the bags."""
from __future__ import annotations

import importlib.util
import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from hydro_sync_nodes.bag import read_run, write_run
from hydro_sync_nodes.bag.layouts import ERROR_TOPIC, LIVE_NOTE, foxglove_layout, plotjuggler_layout
from hydro_sync_nodes.contract import TOPIC_DIAGNOSTICS, TOPIC_VIZ
from hydro_sync_nodes.engine.scenario import load_scenario, scenario_from_dict
from hydro_sync_nodes.engine.simulate import simulate

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / 'config' / 'scenarios'
SHIPPED = {'s0': 's0_step_disturbances.yaml', 'b0': 'b0_arc_arm.yaml'}
_spec = importlib.util.spec_from_file_location('_foxglove_tools', Path(__file__).parent / 'foxglove' / 'tools.py')
foxglove = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(foxglove)


@pytest.mark.parametrize('name', SHIPPED)
def test_the_shipped_layouts_are_what_hydrosync_layout_writes(name):
    sc = load_scenario(SCENARIOS / SHIPPED[name])
    assert json.loads((REPO / 'config' / 'layouts' / f'{name}_foxglove.json').read_text()) == foxglove_layout(sc)
    assert (REPO / 'config' / 'layouts' / f'{name}_plotjuggler.xml').read_text() == plotjuggler_layout(sc)


def _leaves(tree):
    if isinstance(tree, str):
        return [tree]
    return _leaves(tree['first']) + _leaves(tree['second'])


def _short(name: str, duration: float):
    sc = scenario_from_dict({**load_scenario(SCENARIOS / name).resolved(), 'duration': duration}, name, SCENARIOS)
    return sc, simulate(sc)


@pytest.mark.parametrize(('name', 'namespace'), [('b0_arc_arm.yaml', ''), ('s0_step_disturbances.yaml', '/cell_a')])
def test_every_foxglove_panel_plots_a_field_the_bag_has(tmp_path, name, namespace):
    sc, log = _short(name, 0.05)
    write_run(log, tmp_path / 'bag', namespace=namespace)
    run = read_run(tmp_path / 'bag')
    layout = foxglove_layout(sc, namespace)
    config = layout['configById']
    panels = _leaves(layout['layout'])
    tabs = config['Tab!arms']['tabs']
    assert [t['title'] for t in tabs] == [f'arm_{i + 1}' for i in range(sc.n_followers)]
    for tab in tabs:
        panels += _leaves(tab['layout'])
    assert set(panels) == set(config)  # every panel is placed, none is missing a config
    assert config['3D!arms']['topics'] == {namespace + TOPIC_VIZ: {'visible': True}}
    assert config['DiagnosticSummary!nodes']['topicToRender'] == TOPIC_DIAGNOSTICS  # outside the namespace
    namespaced = foxglove_layout(sc, namespace, 'namespaced')['configById']['DiagnosticSummary!nodes']
    assert namespaced['topicToRender'] == namespace + TOPIC_DIAGNOSTICS
    series = {f.index: f for f in run.followers}
    for pid, panel in config.items():
        # a panel that needs a stream only the recorder reads by default says so in its title
        recorder_only = any(ERROR_TOPIC in q['value'] or re.search(r'/(plant_state|plant_internals|controller_state)\.',
                                                                   q['value']) for q in panel.get('paths', []))
        assert (LIVE_NOTE in panel.get('foxglovePanelTitle', '')) == recorder_only, pid
        for path in panel.get('paths', []):
            topic, field, index = re.fullmatch(r'(/[^.]+)\.([a-z_.\[\]0-9]+?)\[(\d+)\]', path['value']).groups()
            if topic == ERROR_TOPIC:
                assert field in {f'arm_{i + 1}' for i in series} and int(index) < len(log.followers[0].joint_names)
                continue
            assert topic.startswith(namespace + '/'), path
            if field == 'points[0].positions':
                assert int(index) < run.reference.positions.shape[1]
                continue
            arm, leaf = re.fullmatch(rf'{namespace}/arm_(\d+)/(\w+)', topic).groups()
            data = getattr(series[int(arm) - 1], leaf)
            assert int(index) < getattr(data, field).shape[1], (pid, path)
    if name.startswith('b0'):
        pressures = config['Plot!arm_1_pressures']['paths']
        internals = run.followers[0].plant_internals.names
        assert [internals[int(p['value'].split('[')[1][:-1])] for p in pressures] == [
            'p1/swing', 'p1/boom', 'p1/stick', 'p2/swing', 'p2/boom', 'p2/stick']
    else:
        assert 'Plot!arm_1_pressures' not in config  # the normalized cylinder has no chamber pressures


def test_the_plotjuggler_layout_names_the_series_plotjuggler_makes_of_the_bag(tmp_path):
    sc, log = _short('b0_arc_arm.yaml', 0.05)
    write_run(log, tmp_path / 'bag')
    run = read_run(tmp_path / 'bag')
    root = ET.fromstring(plotjuggler_layout(sc))
    curves = {c.get('name') for c in root.iter('curve')}
    # PlotJuggler's names: a JointState entry <topic>/<name>/<field>, other arrays <topic>/<field>[k]
    made = {f'/leader/reference/points[0]/positions[{k}]' for k in range(3)}
    for f in run.followers:
        for leaf in ('plant_state', 'command', 'plant_internals'):
            s = getattr(f, leaf)
            made |= {f'{s.topic}/{n}/{field}' for n in s.names for field in ('position', 'velocity', 'effort')}
    snippets = {s.get('name'): s for s in root.iter('snippet')}
    assert curves - made == set(snippets), curves - made
    for snippet in snippets.values():
        assert snippet.findtext('linked_source') in made and snippet.findtext('additional_sources/v1') in made
    assert {t.get('tab_name') for t in root.iter('Tab')} == {'arm_1'}


def test_the_foxglove_user_script_compiles_and_computes_the_tracking_error(tmp_path):
    reason = foxglove.unavailable()
    if reason:
        pytest.skip(reason)
    sc, log = _short('s0_step_disturbances.yaml', 0.5)
    write_run(log, tmp_path / 'bag')
    layout = foxglove_layout(sc)
    source = layout['userNodes']['tracking_error']['sourceCode']
    decoded = foxglove.decode(tmp_path / 'bag', ['/leader/reference'] + [f'/arm_{i + 1}/plant_state' for i in range(3)],
                              only=True)
    (tmp_path / 'decoded.json').write_text(json.dumps(decoded))
    got = foxglove.run_user_script(source, tmp_path / 'decoded.json', tmp_path)
    assert got['output'] == ERROR_TOPIC and len(got['outputs']) == sc.n_steps
    errors = np.array([[row['value'][f'arm_{i + 1}'][0] for i in range(3)] for row in got['outputs']])
    expected = np.stack([f.true_position[:, 0] - log.reference_position[:, 0] for f in log.followers], axis=1)
    assert np.array_equal(errors, expected)  # the same IEEE operations: bit for bit
    assert [row['logTime'] for row in got['outputs']] == [k * sc.dt_ns for k in range(sc.n_steps)]
