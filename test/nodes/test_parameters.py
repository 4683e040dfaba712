"""Node parameters: one table (nodes/params.py) for --help, types, errors and the read-only parameter services."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from hydro_sync_nodes.core.controllers.ftsmc import FtsmcParams
from hydro_sync_nodes.core.schema import schema
from hydro_sync_nodes.nodes import graph_spec, params
from hydro_sync_nodes.nodes.system import ProcessGroup, free_domain_id, node_command, ros_env

BIN = Path(sys.executable).parent


@pytest.mark.parametrize('kind', ['leader', 'follower', 'plant', 'recorder', 'conductor', 'hardware_sim', 'composed'])
def test_help_prints_the_parameters_of_the_table(kind):
    proc = subprocess.run([str(BIN / f'hydrosync_{kind}'), '--help'], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stderr == '', proc.stderr
    assert proc.stdout.startswith(f'usage: hydrosync_{kind} ')
    kinds = graph_spec.KINDS if kind == 'composed' else [kind]
    for p in params.PARAMETERS:
        if any(k in p.kinds for k in kinds) and not (kind == 'composed' and p.name == 'follower'):
            line = next(line for line in proc.stdout.splitlines() if line.split()[:1] == [p.name])
            assert p.type in line and p.description in line


@pytest.fixture
def config(kit, tmp_path):
    path = tmp_path / 'config.yaml'
    path.write_text(kit.scenario('s0_step_disturbances.yaml', duration=0.1).resolved_yaml())
    return path


def _node(kind: str, *ros_args: str, env: dict | None = None, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', f'hydro_sync_nodes.nodes.{kind}', '--ros-args', *ros_args],
                          capture_output=True, text=True, timeout=timeout, env=env or ros_env(free_domain_id()))


@pytest.mark.parametrize(('kind', 'args', 'needle'), [
    ('leader', ['-p', 'startup_timeout:=abc'], 'parameter startup_timeout must be a number (double), got string'),
    ('follower', ['-p', 'follower:=2.5'], 'parameter follower must be an integer, got double 2.5'),
    ('recorder', ['-p', 'out:=true'], 'parameter out must be a string, got boolean True'),
    ('leader', ['-p', 'use_sim_time:=3'], 'parameter use_sim_time must be true or false'),
    ('plant', ['-p', 'startup_timout:=1'], "unknown parameter(s) startup_timout (did you mean 'startup_timeout'?)"),
    ('plant', ['-p'], 'bad ROS arguments'),
])
def test_a_wrong_parameter_is_one_line_and_exit_2(config, kind, args, needle):
    proc = _node(kind, '-p', f'scenario:={config}', *args)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert needle in lines[-1] and lines[-1].startswith('hydro_sync_nodes: error: '), proc.stderr
    assert 'Traceback' not in proc.stderr and len([x for x in lines if 'error' in x]) <= 2  # rcl's own line too


def test_a_missing_required_parameter_is_one_line_and_exit_2():
    proc = _node('leader')
    assert proc.returncode == 2 and 'Traceback' not in proc.stderr
    assert proc.stderr.strip() == ('hydro_sync_nodes: error: leader: parameter scenario is required (path of the '
                                   'resolved scenario YAML of the run (every node loads the same file)); e.g. '
                                   '--ros-args -p scenario:=CONFIG.yaml (see --help)')


def test_an_integer_is_taken_for_a_double(config):
    proc = _node('leader', '-p', f'scenario:={config}', '-p', 'startup_timeout:=1')  # alone: nobody to match
    assert proc.returncode == 1 and 'Traceback' not in proc.stderr
    assert 'discovery timed out after 1 s' in proc.stdout + proc.stderr


_CLIENT = '''
import json, sys
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

rclpy.init()
node = rclpy.create_node('param_probe', start_parameter_services=False)
client = AsyncParameterClient(node, sys.argv[1])
assert client.wait_for_services(timeout_sec=30.0), 'no parameter services'

def wait(future):
    rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
    return future.result()

names = sorted(wait(client.list_parameters()).result.names)
values = wait(client.get_parameters(['startup_timeout', 'follower', 'scenario', 'mode'])).values
described = wait(client.describe_parameters(['startup_timeout'])).descriptors[0]
refused = wait(client.set_parameters([Parameter('wait_budget', value=0.9)])).results[0]
gains = {d.name: {'type': d.type, 'description': d.description, 'read_only': d.read_only,
                  'constraints': d.additional_constraints,
                  'range': [[r.from_value, r.to_value] for r in d.floating_point_range]}
         for d in wait(client.describe_parameters(['K2', 'gamma', 'switch'])).descriptors}
gains['K2']['value'] = wait(client.get_parameters(['K2'])).values[0].double_value
gain_refused = wait(client.set_parameters([Parameter('K2', value=9.0)])).results[0]
print(json.dumps({'gains': gains, 'gain_set_ok': gain_refused.successful, 'names': names, 'startup_timeout': values[0].double_value, 'follower': values[1].integer_value,
                  'scenario': values[2].string_value, 'mode': values[3].string_value,
                  'read_only': described.read_only, 'description': described.description,
                  'set_ok': refused.successful, 'set_reason': refused.reason}))
node.destroy_node()
rclpy.shutdown()
'''


def test_ros2_param_sees_the_read_only_parameters(config, tmp_path):
    env = ros_env(free_domain_id())
    with ProcessGroup() as group:
        argv = node_command('follower', config, 'lockstep', follower=2, params={'startup_timeout': 30})
        group.start('follower_2', argv, env, tmp_path / 'follower_2.log')
        proc = subprocess.run([sys.executable, '-c', textwrap.dedent(_CLIENT), '/follower_2'], capture_output=True,
                              text=True, env=env, timeout=90)
        assert group.procs[0].running, (tmp_path / 'follower_2.log').read_text()
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    declared = {p.name for p in params.for_kind('follower')}
    assert declared <= set(got['names'])
    assert (got['startup_timeout'], got['follower'], got['scenario'], got['mode']) == (30.0, 2, str(config), 'lockstep')
    assert got['read_only'] and got['description'].startswith('wall time to wait')
    assert not got['set_ok'] and 'read-only' in got['set_reason']
    # the law's gains, described from its parameter schema (scenario S0: ftsmc with K2 = 5)
    gains = got['gains']
    assert set(schema(FtsmcParams)) and {s.name for s in schema(FtsmcParams)} <= set(got['names'])
    assert gains['K2'] == {'type': 3, 'description': 'linear reaching gain [1/s]', 'read_only': True,
                           'constraints': '>= 0', 'range': [[0.0, float('inf')]], 'value': 5.0}
    assert gains['gamma']['constraints'] == 'in (0, 1)' and gains['gamma']['range'] == [[0.0, 1.0]]
    assert gains['switch']['type'] == 4 and gains['switch']['constraints'] == "one of ('tanh', 'sat', 'sign')"
    assert not got['gain_set_ok']


def test_a_gain_given_to_a_follower_is_refused_with_where_to_set_it(config):
    proc = _node('follower', '-p', f'scenario:={config}', '-p', 'follower:=1', '-p', 'K2:=3.0')
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == (
        "hydro_sync_nodes: error: follower_1: parameter K2 is a gain of controller 'ftsmc', read-only on the node: "
        'set it in the scenario (controller.params.K2) so that the run records it')
