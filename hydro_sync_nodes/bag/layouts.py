"""Foxglove and PlotJuggler layouts for the bags of a scenario (``hydrosync layout``).

Per arm: its position against the leader reference, its tracking error ``e_i = x_i - x_0 - Delta_i``,
its command and the applied input, and, for plants with chamber pressures, those pressures; beside
them the ``/diagnostics`` of the nodes (distributed bags) and a 3D view of ``/viz/arms``. The topics
are those of the bag contract (``interfaces_doc/topics.md``), under the run's namespace if it has
one. ``config/layouts/`` holds the layouts of S0 and B0; ``test/bag/test_layouts.py`` keeps them
equal to what this module generates.

Foxglove: the error comes from a user script of the layout (``/studio_script/tracking_error``),
PlotJuggler: from custom math series (``arm_<i>/error/<joint>``). PlotJuggler names a
``JointState`` entry ``<topic>/<name>/<field>`` and other arrays ``<topic>/<field>[k]``.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import TYPE_CHECKING
from xml.sax.saxutils import escape, quoteattr

from hydro_sync_nodes.contract import (
    TOPIC_DIAGNOSTICS,
    TOPIC_REFERENCE,
    TOPIC_VIZ,
    arm_topic,
    joint_name,
    normalize_namespace,
)
from hydro_sync_nodes.core.plants import plant_class
from hydro_sync_nodes.engine.viz import FRAME_ID

if TYPE_CHECKING:
    from hydro_sync_nodes.engine.scenario import Scenario

__all__ = ['ArmSignals', 'foxglove_layout', 'layout_signals', 'plotjuggler_layout']

LIVE_NOTE = ' (live: hydrosync run --live-streams)'
"""Title suffix of a panel that reads plant_state or plant_internals: in every bag, but published live only with
``--live-streams`` (the recorder alone reads them otherwise)."""
_COLORS = ('#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2', '#7f7f7f')
ERROR_TOPIC = '/studio_script/tracking_error'


@dataclass(frozen=True)
class ArmSignals:
    """What the layouts plot of one arm (0-based ``index``)."""

    index: int
    joints: tuple[str, ...]
    inputs: tuple[str, ...]
    offsets: tuple[float, ...]
    pressures: tuple[tuple[str, int], ...]
    """``(name, column of plant_internals)`` of each chamber pressure [Pa]."""

    @property
    def name(self) -> str:
        return f'arm_{self.index + 1}'


def layout_signals(scenario: Scenario) -> list[ArmSignals]:
    """The signals of every arm of ``scenario``."""
    from hydro_sync_nodes.core.plants import plant_class
    from hydro_sync_nodes.engine.agents import PlantSimulator

    sim = PlantSimulator(scenario)
    pressures = plant_class(scenario.plant.kind).pressure_internals
    out = []
    for i, plant in enumerate(sim.plants):
        internals = sim.internal_names(i)
        offsets = scenario.offset(i) or (0.0,) * plant.n_joints
        out.append(ArmSignals(i, tuple(plant.joint_names), tuple(plant.input_names), tuple(float(v) for v in offsets),
                              tuple((p, internals.index(p)) for p in pressures if p in internals)))
    return out


# --------------------------------------------------------------------------- Foxglove


def _plot(title: str, paths: list[tuple[str, str]], y_label: str = '') -> dict:
    return {
        'paths': [{'value': value, 'enabled': True, 'timestampMethod': 'receiveTime', 'label': label,
                   'color': _COLORS[k % len(_COLORS)]} for k, (value, label) in enumerate(paths)],
        'showXAxisLabels': True,
        'showYAxisLabels': True,
        'showLegend': True,
        'legendDisplay': 'floating',
        'showPlotValuesInLegend': True,
        'isSynced': True,
        'xAxisVal': 'timestamp',
        'sidebarDimension': 240,
        'foxglovePanelTitle': title if not y_label else f'{title} [{y_label}]',
    }


def _stack(ids: list[str], direction: str = 'column') -> dict | str:
    """A mosaic tree splitting its panels evenly."""
    if len(ids) == 1:
        return ids[0]
    half = len(ids) // 2
    return {'first': _stack(ids[:half], direction), 'second': _stack(ids[half:], direction), 'direction': direction,
            'splitPercentage': 100.0 * half / len(ids)}


def _error_script(arms: list[ArmSignals], ns: str) -> str:
    inputs = [ns + TOPIC_REFERENCE] + [ns + arm_topic(a.index, 'plant_state') for a in arms]
    fields = '\n'.join(f'  {a.name}: number[];' for a in arms)
    names = ', '.join(f'{json.dumps(ns + arm_topic(a.index, "plant_state"))}: {json.dumps(a.name)}' for a in arms)
    offsets = ', '.join(f'{json.dumps(a.name)}: {json.dumps(list(a.offsets))}' for a in arms)
    union = ' | '.join(f'Input<{json.dumps(t)}>' for t in inputs)
    return f'''// Tracking error e_i = x_i - x_0 - Delta_i of every arm, per joint (interfaces_doc/topics.md), from the
// leader reference and each arm's plant_state of the same step: one message per step once all are in.
import {{ Input }} from "./types";

export const inputs = {json.dumps(inputs)};
export const output = {json.dumps(ERROR_TOPIC)};

type Output = {{
{fields}
}};

type Step = {{ reference?: number[]; arms: Record<string, number[]> }};

const reference = {json.dumps(ns + TOPIC_REFERENCE)};
const names: Record<string, string> = {{ {names} }};
const offsets: Record<string, number[]> = {{ {offsets} }};
const pending = new Map<string, Step>();

export default function script(event: {union}): Output | undefined {{
  const key = `${{event.receiveTime.sec}}.${{event.receiveTime.nsec}}`;
  const step: Step = pending.get(key) ?? {{ arms: {{}} }};
  const message = event.message as any;
  if (event.topic === reference) {{
    step.reference = Array.from(message.points[0].positions as ArrayLike<number>);
  }} else {{
    step.arms[names[event.topic] ?? event.topic] = Array.from(message.position as ArrayLike<number>);
  }}
  pending.set(key, step);
  if (step.reference === undefined || Object.keys(step.arms).length < {len(arms)}) {{
    if (pending.size > 2000) {{
      pending.delete(pending.keys().next().value as string);  // a step that never completes (seeking)
    }}
    return undefined;
  }}
  pending.delete(key);
  const x0 = step.reference;
  const out: Record<string, number[]> = {{}};
  for (const name of Object.values(names)) {{
    const x = step.arms[name] ?? [];
    const delta = offsets[name] ?? [];
    out[name] = x0.map((x0j, j) => (x[j] ?? 0) - x0j - (delta[j] ?? 0));
  }}
  return out as Output;
}}
'''


def foxglove_layout(scenario: Scenario, namespace: str = '', global_topics: str = 'absolute') -> dict:
    """A Foxglove layout (import it with Layouts > Import from file) for bags of ``scenario``; ``global_topics``:
    where the run put ``diagnostics`` (``hydrosync run --global-topics``)."""
    ns = normalize_namespace(namespace)
    diagnostics = TOPIC_DIAGNOSTICS if global_topics == 'absolute' else ns + TOPIC_DIAGNOSTICS
    arms = layout_signals(scenario)
    unit = plant_class(scenario.plant.kind).position_unit.split(',')[0]  # 'm, normalized' is plotted in m
    config: dict[str, dict] = {}
    tabs = []
    for a in arms:
        ps, cmd, pi = (ns + arm_topic(a.index, leaf) for leaf in ('plant_state', 'command', 'plant_internals'))
        ids = []
        for j, joint in enumerate(a.joints):
            pid = f'Plot!{a.name}_{joint}_position'
            config[pid] = _plot(f'{a.name} {joint}: position and reference{LIVE_NOTE}',
                                [(f'{ps}.position[{j}]', f'{a.name}/{joint}'),
                                 (f'{ns}{TOPIC_REFERENCE}.points[0].positions[{j}]', f'leader/{joint}')], unit)
            ids.append(pid)
        eid = f'Plot!{a.name}_error'
        config[eid] = _plot(f'{a.name}: tracking error e = x - x0 - delta{LIVE_NOTE}',
                            [(f'{ERROR_TOPIC}.{a.name}[{j}]', joint) for j, joint in enumerate(a.joints)], unit)
        ids.append(eid)
        uid = f'Plot!{a.name}_command'
        config[uid] = _plot(f'{a.name}: command and applied input{LIVE_NOTE}',
                            [(f'{cmd}.effort[{k}]', f'command {u}') for k, u in enumerate(a.inputs)]
                            + [(f'{ps}.effort[{k}]', f'applied {u}') for k, u in enumerate(a.inputs)])
        ids.append(uid)
        if a.pressures:
            qid = f'Plot!{a.name}_pressures'
            config[qid] = _plot(f'{a.name}: chamber pressures{LIVE_NOTE}', [(f'{pi}.position[{col}]', name)
                                                                 for name, col in a.pressures], 'Pa')
            ids.append(qid)
        tabs.append({'title': a.name, 'layout': _stack(ids)})
    config['Tab!arms'] = {'activeTabIdx': 0, 'tabs': tabs}
    config['3D!arms'] = {
        'cameraState': {'distance': 8.0 + 2.0 * len(arms), 'perspective': True, 'phi': 65.0, 'thetaOffset': 60.0,
                        'targetOffset': [0.0, 0.0, 0.5], 'target': [0.0, 0.0, 0.0],
                        'targetOrientation': [0.0, 0.0, 0.0, 1.0], 'fovy': 45.0, 'near': 0.1, 'far': 500.0},
        'followMode': 'follow-pose',
        'followTf': FRAME_ID,
        'scene': {},
        'transforms': {},
        'topics': {ns + TOPIC_VIZ: {'visible': True}},
        'layers': {'grid': {'visible': True, 'frameLocked': True, 'label': 'Grid', 'instanceId': 'grid',
                            'layerId': 'foxglove.Grid', 'size': 10, 'divisions': 10, 'lineWidth': 1,
                            'color': '#248eff', 'position': [0, 0, 0], 'rotation': [0, 0, 0], 'frameId': FRAME_ID}},
        'publish': {'type': 'point', 'poseTopic': '/move_base_simple/goal', 'pointTopic': '/clicked_point',
                    'poseEstimateTopic': '/initialpose', 'poseEstimateXDeviation': 0.5,
                    'poseEstimateYDeviation': 0.5, 'poseEstimateThetaDeviation': 0.26179939},
        'imageMode': {},
        'foxglovePanelTitle': f'arms ({ns + TOPIC_VIZ})',
    }
    config['DiagnosticSummary!nodes'] = {'minLevel': 0, 'pinnedIds': [], 'hardwareIdFilter': '',
                                         'topicToRender': diagnostics, 'sortByLevel': True,
                                         'foxglovePanelTitle': 'node diagnostics (distributed runs)'}
    left = {'first': '3D!arms', 'second': 'DiagnosticSummary!nodes', 'direction': 'column', 'splitPercentage': 65.0}
    return {
        'configById': config,
        'globalVariables': {},
        'userNodes': {'tracking_error': {'name': 'tracking_error', 'sourceCode': _error_script(arms, ns)}},
        'playbackConfig': {'speed': 1.0},
        'layout': {'first': left, 'second': 'Tab!arms', 'direction': 'row', 'splitPercentage': 40.0},
    }


# --------------------------------------------------------------------------- PlotJuggler


def _curve(name: str, k: int) -> str:
    return f'       <curve name={quoteattr(name)} color="{_COLORS[k % len(_COLORS)]}"/>'


def _area(title: str, curves: list[str]) -> list[str]:
    return ([f'     <DockArea name={quoteattr(title)}>',
             '      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">',
             '       <range left="0" right="1" top="1" bottom="-1"/>', '       <limitY/>']
            + [_curve(c, k) for k, c in enumerate(curves)] + ['      </plot>', '     </DockArea>'])


def plotjuggler_layout(scenario: Scenario, namespace: str = '') -> str:
    """A PlotJuggler layout (File > Load layout) for bags of ``scenario``, one tab per arm."""
    ns = normalize_namespace(namespace)
    arms = layout_signals(scenario)
    lines = ["<?xml version='1.0' encoding='UTF-8'?>", '<root>',
             ' <tabbed_widget name="Main Window" parent="main_window">']
    snippets = []
    ref = f'{ns}{TOPIC_REFERENCE}/points[0]/positions'
    for a in arms:
        ps, cmd, pi = (ns + arm_topic(a.index, leaf) for leaf in ('plant_state', 'command', 'plant_internals'))
        areas = []
        for j, joint in enumerate(a.joints):
            series = f'{ps}/{joint_name(a.index, joint)}/position'
            areas.append(_area(f'{a.name} {joint}: position and reference{LIVE_NOTE}', [series, f'{ref}[{j}]']))
            snippets.append((f'{a.name}/error/{joint}', series, f'{ref}[{j}]', a.offsets[j]))
        areas.append(_area(f'{a.name}: tracking error{LIVE_NOTE}', [f'{a.name}/error/{joint}' for joint in a.joints]))
        areas.append(_area(f'{a.name}: command and applied input{LIVE_NOTE}',
                           [f'{cmd}/{joint_name(a.index, u)}/effort' for u in a.inputs]
                           + [f'{ps}/{joint_name(a.index, j)}/effort' for j in a.joints][:len(a.inputs)]))
        if a.pressures:
            areas.append(_area(f'{a.name}: chamber pressures [Pa]{LIVE_NOTE}',
                               [f'{pi}/{name}/position' for name, _ in a.pressures]))
        sizes = ';'.join(f'{1.0 / len(areas):.6f}' for _ in areas)
        lines += [f'  <Tab tab_name="{a.name}" containers="1">', '   <Container>',
                  f'    <DockSplitter orientation="-" sizes="{sizes}" count="{len(areas)}">']
        for area in areas:
            lines += area
        lines += ['    </DockSplitter>', '   </Container>', '  </Tab>']
    lines += ['  <currentTabIndex index="0"/>', ' </tabbed_widget>', ' <use_relative_time_offset enabled="0"/>',
              ' <customMathEquations>']
    for name, series, reference, offset in snippets:
        lines += [f'  <snippet name={quoteattr(name)}>', '   <global></global>',
                  f'   <function>{escape(f"return value - v1 - ({offset!r})")}</function>',
                  f'   <linked_source>{escape(series)}</linked_source>',
                  f'   <additional_sources><v1>{escape(reference)}</v1></additional_sources>', '  </snippet>']
    lines += [' </customMathEquations>', ' <snippets/>', '</root>', '']
    return '\n'.join(lines)
