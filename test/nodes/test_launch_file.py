"""launch/hydro_sync.launch.py: it starts the node set `hydrosync run` starts, with Jazzy's launch API only.

launch and launch_ros are not installable from PyPI. Here the file is (1) compiled and checked
against the names and keywords Jazzy's launch 3.4 / launch_ros 0.26 provide, (2) executed with
stand-ins of those modules that record what it creates, and compared with
:func:`~hydro_sync_nodes.nodes.node_set.node_set`; (3) run for real, as ``ros2 launch`` runs it, from a
colcon install with Jazzy's launch sources (``../shared/vendor/ros2_launch_jazzy``; skipped where they are absent).
"""
from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from hydro_sync_nodes.bag import read_run
from hydro_sync_nodes.nodes.node_set import RunFiles, node_set, prepare_run, record_socket

LAUNCH = 'launch/hydro_sync.launch.py'

JAZZY = {
    # module -> name -> (positional parameters, keyword parameters) of the Jazzy signatures
    'launch': {'LaunchDescription': (('initial_entities',), {'initial_entities', 'deprecated_reason'}),
               'LaunchService': ((), {'argv', 'noninteractive', 'debug'})},
    'launch.actions': {
        'DeclareLaunchArgument': (('name',), {'name', 'default_value', 'description', 'choices'}),
        'LogInfo': ((), {'msg'}),
        'OpaqueFunction': ((), {'function', 'args', 'kwargs'}),
        'RegisterEventHandler': (('event_handler',), {'event_handler'}),
        'IncludeLaunchDescription': (('launch_description_source',), {'launch_description_source',
                                                                      'launch_arguments'}),
        'SetEnvironmentVariable': (('name', 'value'), {'name', 'value'}),
        'Shutdown': ((), {'reason'}),
    },
    'launch.event_handlers': {'OnProcessExit': ((), {'target_action', 'on_exit'})},
    'launch.substitutions': {'LaunchConfiguration': (('variable_name',), {'variable_name', 'default'})},
    'launch_ros.actions': {'Node': ((), {
        'executable', 'package', 'name', 'namespace', 'exec_name', 'parameters', 'remappings', 'ros_arguments',
        'arguments',  # launch_ros.actions.Node, then launch.actions.ExecuteProcess / ExecuteLocal:
        'prefix', 'cwd', 'env', 'additional_env', 'shell', 'sigterm_timeout', 'sigkill_timeout', 'emulate_tty',
        'output', 'output_format', 'cached_output', 'log_cmd', 'on_exit', 'respawn', 'respawn_delay'})},
}


def _imports(tree):
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split('.')[0] in ('launch', 'launch_ros'):
            for alias in node.names:
                out[alias.asname or alias.name] = (node.module, alias.name)
        elif isinstance(node, ast.Import):
            assert all(a.name.split('.')[0] not in ('launch', 'launch_ros') for a in node.names)
    return out


def test_the_launch_file_compiles_and_uses_only_what_jazzy_provides(repo):
    source = (repo / LAUNCH).read_text()
    tree = ast.parse(source)
    compile(source, LAUNCH, 'exec')
    names = _imports(tree)
    assert names, 'the launch file imports nothing from launch'
    for alias, (module, name) in names.items():
        assert name in JAZZY.get(module, {}), f'{module}.{name} is not in Jazzy\'s launch API (as checked here)'
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)
             and n.func.id in names]
    assert {names[c.func.id][1] for c in calls} >= {'Node', 'DeclareLaunchArgument', 'OpaqueFunction',
                                                     'LaunchConfiguration'}
    for call in calls:
        module, name = names[call.func.id]
        positional, keywords = JAZZY[module][name]
        assert len(call.args) <= len(positional), f'{name}: {len(call.args)} positional arguments'
        assert all(k.arg is not None for k in call.keywords), f'{name}: ** arguments cannot be checked'
        unknown = {k.arg for k in call.keywords} - keywords
        assert not unknown, f'{name} has no keyword {unknown} in Jazzy'
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert 'generate_launch_description' in functions


_STANDINS = {
    'launch/__init__.py': '''
        from ._record import Recorded
        class LaunchDescription(Recorded): pass
    ''',
    'launch/_record.py': '''
        CREATED = []
        class Recorded:
            def __init__(self, *args, **kwargs):
                self.args, self.kwargs = args, kwargs
                CREATED.append(self)
    ''',
    'launch/actions.py': '''
        from ._record import Recorded
        class DeclareLaunchArgument(Recorded): pass
        class LogInfo(Recorded): pass
        class OpaqueFunction(Recorded): pass
        class RegisterEventHandler(Recorded): pass
    ''',
    'launch/event_handlers.py': '''
        from ._record import Recorded
        class OnProcessExit(Recorded): pass
    ''',
    'launch/substitutions.py': '''
        class LaunchConfiguration:
            def __init__(self, variable_name, default=None):
                self.name = variable_name
            def perform(self, context):
                return context[self.name]
    ''',
    'launch_ros/__init__.py': '',
    'launch_ros/actions.py': '''
        from launch._record import Recorded
        class Node(Recorded): pass
    ''',
}

_DRIVER = '''
import json, runpy, sys
ns = runpy.run_path(sys.argv[1])
description = ns['generate_launch_description']()
declared = [a for a in description.args[0] if type(a).__name__ == 'DeclareLaunchArgument']
values = {a.args[0]: a.kwargs.get('default_value') for a in declared}
values.update(json.loads(sys.argv[2]))
opaque = [a for a in description.args[0] if type(a).__name__ == 'OpaqueFunction']
actions = opaque[0].kwargs['function'](values)
nodes = [a.kwargs for a in actions if type(a).__name__ == 'Node']
handlers = [a.args[0].kwargs['target_action'].kwargs['executable'] for a in actions
            if type(a).__name__ == 'RegisterEventHandler']
print(json.dumps({'declared': {a.args[0]: a.kwargs for a in declared}, 'nodes': nodes, 'handlers': handlers}))
'''


def _run_with_standins(tmp_path, repo, values):
    root = tmp_path / 'standins'
    for rel, text in _STANDINS.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(textwrap.dedent(text))
    (root / 'driver.py').write_text(_DRIVER)
    env = {'PYTHONPATH': f'{root}:{repo}', 'PATH': '/usr/bin:/bin'}
    proc = subprocess.run([sys.executable, str(root / 'driver.py'), str(repo / LAUNCH), json.dumps(values)],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


_EXTERNAL = {'mode': 'realtime', 'plant': 'external', 'command_interface': 'float64_multi_array'}


@pytest.mark.parametrize(('layout', 'namespace', 'remap', 'shape'), [
    ('per_node', '', '', {}),
    ('control', '/cell_a', 'leader/reference:=setpoint a:=/b', {}),
    ('per_node', '/rig', '', _EXTERNAL),
])
def test_the_launch_file_starts_the_node_set_of_hydrosync_run(kit, tmp_path, repo, layout, namespace, remap, shape):
    placed = 'namespaced' if namespace else 'absolute'
    sc = kit.scenario('s0_step_disturbances.yaml', duration=0.1)
    config = tmp_path / 'sc.yaml'
    config.write_text(sc.resolved_yaml())
    got = _run_with_standins(tmp_path, repo, {'scenario': str(config), 'out': str(tmp_path / 'bag'),
                                              'namespace': namespace, 'layout': layout, 'remap': remap,
                                              'global_topics': placed, **shape})
    assert set(got['declared']) == {'scenario', 'mode', 'namespace', 'layout', 'out', 'recording', 'live_streams',
                                    'global_topics', 'remap', 'plant', 'command_interface'}
    assert 'default_value' not in got['declared']['scenario']  # required
    assert got['declared']['mode']['choices'] == ['lockstep', 'realtime']
    assert got['declared']['plant']['choices'] == ['sim', 'external']
    files = prepare_run(sc, tmp_path / 'expected')
    expected = node_set(sc.n_followers, files, namespace=namespace, layout=layout, remaps=remap.split(),
                        global_topics=placed, **shape)
    assert len(got['nodes']) == len(expected)
    for node, spec in zip(got['nodes'], expected, strict=True):
        assert node['package'] == 'hydro_sync_nodes' and node['executable'] == spec.executable
        assert node['arguments'] == spec.arguments
        same_run = RunFiles(tmp_path / 'bag', files.run_dir, files.config, files.status_file, files.profiles)
        assert node['ros_arguments'] == [a.replace(str(tmp_path / 'expected'), str(tmp_path / 'bag'))
                                         .replace(record_socket(files), record_socket(same_run))
                                         for a in spec.ros_arguments]
        assert node['additional_env']['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(tmp_path / 'bag.run' / 'fastdds.xml')
    assert (tmp_path / 'bag.run' / 'config.yaml').read_text() == sc.resolved_yaml()
    assert got['handlers'] == ['hydrosync_recorder']


def test_the_launch_file_default_bag_is_under_runs(kit, tmp_path, repo):
    config = tmp_path / 'short.yaml'
    config.write_text(kit.scenario('s0_step_disturbances.yaml', duration=0.1).resolved_yaml())
    got = _run_with_standins(tmp_path, repo, {'scenario': str(config)})
    out = [a for a in got['nodes'][0]['ros_arguments'] if a.startswith('out:=')][0]
    assert out.startswith(f'out:={tmp_path}/runs/short_')


VENDOR = Path(__file__).resolve().parents[3] / 'shared' / 'vendor' / 'ros2_launch_jazzy'
"""Jazzy's launch, launch_ros and ros2launch as Python sources (not on PyPI); absent outside this workspace."""

_ROS2_LAUNCH = textwrap.dedent("""
    import sys
    from ros2launch.api import get_share_file_path_from_package, launch_a_launch_file
    path = get_share_file_path_from_package(package_name='hydro_sync_nodes', file_name='hydro_sync.launch.py')
    sys.exit(launch_a_launch_file(launch_file_path=path, launch_file_arguments=sys.argv[1:], noninteractive=True))
""")


@pytest.mark.skipif(not (VENDOR / 'site').is_dir(), reason=f'the launch sources are not at {VENDOR}')
@pytest.mark.parametrize('controller', ['ftsmc', 'example_pd'])
def test_ros2_launch_from_a_colcon_install_records_the_bag_sim_writes(colcon_install, example_law_dir, tmp_path,
                                                                       kit, controller):
    """What ``ros2 launch hydro_sync_nodes hydro_sync.launch.py scenario:=... namespace:=/launched`` does, from the
    colcon install, with a built-in law and with the example plugin law (found by every node process through
    ``PYTHONPATH``, as ``hydrosync sim`` finds it)."""
    from hydro_sync_nodes.nodes.system import free_domain_id

    sc = kit.scenario('s0_step_disturbances.yaml', duration=0.1)
    data = yaml.safe_load(sc.resolved_yaml())
    data['controller'] = {'name': controller}
    config = tmp_path / 'sc.yaml'
    config.write_text(yaml.safe_dump(data))
    paths = [str(example_law_dir), str(colcon_install.site), str(VENDOR / 'site'), str(VENDOR / 'stubs')]
    env = {**colcon_install.env, 'PYTHONPATH': os.pathsep.join(paths), 'AMENT_PREFIX_PATH': str(colcon_install.prefix),
           'ROS_DOMAIN_ID': str(free_domain_id()), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    sim = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'sim', str(config), '--out',
                          str(tmp_path / 'sim')], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert sim.returncode == 0, sim.stderr
    out = tmp_path / 'bag'
    proc = subprocess.run([sys.executable, '-c', _ROS2_LAUNCH, f'scenario:={config}', f'out:={out}',
                           'namespace:=/launched'], capture_output=True, text=True, env=env, cwd=tmp_path,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    run = read_run(out)
    assert run.namespace == '/launched' and run.metadata['status'] == 'completed'
    assert run.metadata['controller'] == controller
    assert kit.assert_same_messages(tmp_path / 'sim', out) > 100 * 19
