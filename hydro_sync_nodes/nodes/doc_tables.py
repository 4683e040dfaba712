"""The tables of ``interfaces_doc/nodes.md``, rendered from :mod:`graph_spec`, :mod:`qos` and :mod:`params`.

``test/nodes/test_nodes_doc.py`` checks that the document holds exactly these tables; after a
change to the declarations, ``python -m hydro_sync_nodes.nodes.doc_tables`` prints them.
"""
from __future__ import annotations

from .graph_spec import DECLARATIONS, KINDS
from .params import PARAMETERS
from .qos import DEADLINE_PERIODS, MIN_DEADLINE, PROFILES

__all__ = ['TABLES', 'endpoint_table', 'parameter_table', 'qos_table', 'render_all']

_USE = {
    'stream': 'offered by every publisher of a contract topic',
    'stream_in': 'requested by followers, plant and leader',
    'record': 'requested by the recorder',
    'clock': 'clock publisher and the leader\'s clock subscription',
    'viz': 'viz/arms publisher (plant)',
    'status': 'hydro_sync/node_status publishers',
    'status_in': 'hydro_sync/node_status subscriptions',
    'diagnostics': 'diagnostics publishers (every node)',
    'diagnostics_in': 'the recorder\'s diagnostics subscription',
    'hardware_in': 'followers\' joint_states subscriptions with an external plant',
    'hardware_record': 'the recorder\'s joint_states subscriptions with an external plant',
    'hardware_out': 'followers\' Float64MultiArray command publishers (what ros2_control requests)',
}


def _seconds(value: float | None) -> str:
    return 'infinite' if value is None else f'{value:g} s'


def endpoint_table() -> str:
    rows = ['| node | dir | topic | type | QoS | scope | condition | rate |', '|---|---|---|---|---|---|---|---|']
    for d in DECLARATIONS:
        cond = d.condition or ('implicit (rclpy)' if d.implicit else '-')
        rows.append(f'| {d.kind} | {d.direction} | `{d.topic}` | `{d.msgtype}` | {d.qos} | {d.scope} | {cond} | {d.rate} |')
    return '\n'.join(rows)


def qos_table() -> str:
    rows = ['| profile | reliability | history | depth | durability | deadline | liveliness | lease | used by |',
            '|---|---|---|---|---|---|---|---|---|']
    for name, p in PROFILES.items():
        if name in ('stream', 'stream_in'):
            deadline = f'lockstep: infinite; realtime: max({DEADLINE_PERIODS} dt, {MIN_DEADLINE * 1e3:g} ms)'
        else:
            deadline = _seconds(p.deadline)
        rows.append(f'| {name} | {p.reliability} | {p.history} | {p.depth} | {p.durability} | {deadline} | '
                    f'{p.liveliness} | {_seconds(p.lease)} | {_USE[name]} |')
    return '\n'.join(rows)


def parameter_table() -> str:
    rows = ['| parameter | nodes | type | default | description |', '|---|---|---|---|---|']
    for p in PARAMETERS:
        rest = [k for k in p.kinds if k not in KINDS]
        kinds = ', '.join(['all', *rest]) if set(KINDS) <= set(p.kinds) else ', '.join(p.kinds)
        if p.required:
            default = 'required'
        elif isinstance(p.default, bool):
            default = f'`{str(p.default).lower()}`'
        else:
            default = f'`{p.default!r}`'
        rows.append(f'| `{p.name}` | {kinds} | {p.type} | {default} | {p.description} |')
    return '\n'.join(rows)


TABLES = {'endpoints': endpoint_table, 'qos': qos_table, 'parameters': parameter_table}
"""Marker name in the document -> renderer (``<!-- <name>:begin -->`` ... ``<!-- <name>:end -->``)."""


def render_all() -> str:
    return '\n\n'.join(f'<!-- {name}:begin -->\n{fn()}\n<!-- {name}:end -->' for name, fn in TABLES.items())


if __name__ == '__main__':
    print(render_all())
