"""The node set of a run (nodes/node_set.py): the one description `hydrosync run` and the launch file start."""
from __future__ import annotations

import sys

import pytest

from hydro_sync_nodes.nodes import graph_spec, params
from hydro_sync_nodes.nodes.node_set import (
    LAYOUTS,
    ProcessSpec,
    RunFiles,
    node_environment,
    node_set,
    prepare_run,
    process_groups,
    record_socket,
)
from hydro_sync_nodes.nodes.system import ProcessGroup, run_system


@pytest.fixture
def files(kit, tmp_path):
    return prepare_run(kit.scenario('s0_step_disturbances.yaml', duration=0.1), tmp_path / 'bag')


def test_prepare_run_writes_the_config_and_the_fast_dds_profile(kit, tmp_path):
    sc = kit.scenario('s0_step_disturbances.yaml', duration=0.1)
    files = prepare_run(sc, tmp_path / 'bag')
    assert files.run_dir == tmp_path / 'bag.run' and files.config.read_text() == sc.resolved_yaml()
    assert 'heartbeatPeriod' in files.profiles.read_text() and not files.status_file.exists()
    with pytest.raises(FileExistsError):
        (tmp_path / 'bag').mkdir()
        prepare_run(sc, tmp_path / 'bag')


@pytest.mark.parametrize('layout', LAYOUTS)
def test_every_node_of_the_graph_is_in_exactly_one_process(files, layout):
    specs = node_set(4, files, layout=layout)
    nodes = [n for s in specs for n in s.nodes]
    assert sorted(nodes) == sorted(graph_spec.node_names(4)) and specs[0].nodes == ('recorder',)
    for s in specs:
        kinds = {n.split('_')[0] for n in s.nodes}
        assert s.kind == (next(iter(kinds)) if len(s.nodes) == 1 else 'composed')
        declared = {p.name for k in kinds for p in params.for_kind(k)}
        assert set(s.parameters) <= declared, s.name  # every -p is a parameter one of its nodes declares
        assert {'scenario', 'mode', 'startup_timeout', 'stall_timeout'} <= set(s.parameters)


def test_each_process_gets_its_own_parameters_and_the_namespace(files):
    specs = {s.name: s for s in node_set(3, files, mode='realtime', namespace='cell_a', compression='lz4',
                                         startup_timeout=7, node_params={'plant': {'max_catchup': 3}})}
    assert list(specs) == ['recorder', 'plant', 'leader', 'follower_1', 'follower_2', 'follower_3']
    rec, plant, f2 = specs['recorder'], specs['plant'], specs['follower_2']
    assert rec.parameters['out'] == str(files.out) and rec.parameters['compression'] == 'lz4'
    assert plant.parameters['status_file'] == str(files.status_file) and plant.parameters['max_catchup'] == 3
    assert f2.parameters['follower'] == 2 and 'out' not in f2.parameters
    assert rec.parameters['startup_timeout'] == 7.0 and rec.parameters['mode'] == 'realtime'
    assert f2.ros_arguments[:2] == ['-r', '__ns:=/cell_a']
    assert f2.ros_arguments[2:] == ['-p', f'scenario:={files.config}', '-p', 'mode:=realtime', '-p',
                                    'startup_timeout:=7.0', '-p', 'stall_timeout:=10.0', '-p',
                                    f'record_socket:={record_socket(files)}', '-p', 'follower:=2']
    assert {s.parameters['record_socket'] for s in specs.values()} == {record_socket(files)}  # one socket per run
    assert f2.executable == 'hydrosync_follower' and f2.module == 'hydro_sync_nodes.nodes.follower'
    assert f2.argv('py') == ['py', '-m', 'hydro_sync_nodes.nodes.follower', '--ros-args', *f2.ros_arguments]
    assert node_set(1, files)[1].ros_arguments[0] == '-p'  # no namespace: no remapping
    assert all('record_socket' not in s.parameters for s in node_set(2, files, recording='topics'))
    live = {s.name: s.parameters.get('live_streams') for s in node_set(2, files, live_streams=True)}
    assert live == {'recorder': None, 'plant': True, 'leader': None, 'follower_1': True, 'follower_2': True}
    with pytest.raises(ValueError, match='unknown recording'):
        node_set(2, files, recording='dds')


def test_every_node_gets_the_remaps_after_the_namespace(files):
    remaps = ['leader/reference:=leader/setpoint', 'arm_1/command:=/arm1/valve']
    specs = node_set(3, files, namespace='/cell_a', remaps=remaps, layout='followers')
    for s in specs:
        assert s.ros_arguments[:6] == ['-r', '__ns:=/cell_a', '-r', remaps[0], '-r', remaps[1]], s.name
        assert s.ros_arguments[6] == '-p'
    assert node_set(1, files, remaps=remaps[:1])[1].ros_arguments[:3] == ['-r', remaps[0], '-p']


@pytest.mark.parametrize(('remap', 'needle'), [
    ('leader/reference=x', 'is not FROM:=TO'),
    (':=x', "'' is not a valid ROS topic name"),
    ('a:=1b', "'1b' is not a valid ROS topic name"),
    ('a b:=c', "'a b' is not a valid ROS topic name"),
    ('__node:=x', '__node is not a topic'),
    ('a:=__ns', '__ns is not a topic'),
])
def test_a_bad_remap_is_refused_naming_it(files, remap, needle):
    with pytest.raises(ValueError, match='remap') as caught:
        node_set(1, files, remaps=[remap])
    assert needle in str(caught.value) and '\n' not in str(caught.value)


def test_the_record_socket_is_abstract_and_differs_between_runs(kit, tmp_path):
    sc = kit.scenario('s0_step_disturbances.yaml', duration=0.1)
    a, b = (record_socket(prepare_run(sc, tmp_path / name)) for name in ('a', 'b'))
    assert a != b and a.startswith('unix-abstract:') and len(a) < 100


def test_a_shared_process_names_its_nodes_and_refuses_disagreeing_parameters(files):
    control = node_set(2, files, layout='control')[1]
    assert control == ProcessSpec('control', ('plant', 'leader', 'follower_1', 'follower_2'), 'composed',
                                  control.parameters)
    assert control.arguments == ['plant', 'leader', 'follower_1', 'follower_2'] and 'follower' not in control.parameters
    assert control.argv('py')[:7] == ['py', '-m', 'hydro_sync_nodes.nodes.composed', 'plant', 'leader', 'follower_1',
                                      'follower_2']
    assert [s.name for s in node_set(5, files, followers_per_process=2)][3:] == ['followers_1-2', 'followers_3-4',
                                                                                  'follower_5']
    with pytest.raises(ValueError, match='differs between the nodes of process control'):
        node_set(2, files, layout='control', node_params={'plant': {'stall_timeout': 3.0, 'status_file': 'x'},
                                                           'leader': {'status_file': 'y'}})
    with pytest.raises(ValueError, match='not a valid ROS namespace'):
        node_set(2, files, namespace='/1cell')
    with pytest.raises(ValueError, match='unknown layout'):
        process_groups(2, 'everything')


def test_the_launch_environment_keeps_a_profile_file_the_shell_names(files):
    assert node_environment(files, {}) == {'PYTHONUNBUFFERED': '1', 'FASTRTPS_DEFAULT_PROFILES_FILE': str(files.profiles)}
    assert node_environment(files, {'FASTDDS_DEFAULT_PROFILES_FILE': '/etc/x.xml'}) == {'PYTHONUNBUFFERED': '1'}


def test_run_system_starts_exactly_the_node_set(kit, tmp_path, monkeypatch):
    sc = kit.scenario('s0_step_disturbances.yaml', duration=0.1)
    started = []

    def start(self, name, argv, env, log_path):
        started.append((name, list(argv), env['ROS_DOMAIN_ID']))
        raise KeyboardInterrupt  # stop before any process exists

    monkeypatch.setattr(ProcessGroup, 'start', start)
    result = run_system(sc, tmp_path / 'bag', layout='followers', namespace='/cell_a', compression='none', domain_id=9)
    assert result.interrupted and not result.ok
    again = prepare_run(sc, tmp_path / 'again')
    first = node_set(sc.n_followers, again, layout='followers', namespace='/cell_a', compression='none')[0]
    name, argv, domain = started[0]
    assert (name, domain) == ('recorder', '9')
    bag_files = RunFiles(tmp_path / 'bag', again.run_dir, again.config, again.status_file, again.profiles)
    assert argv == [sys.executable if a == 'PY' else
                    a.replace(str(tmp_path / 'again'), str(tmp_path / 'bag')).replace(record_socket(again),
                                                                                       record_socket(bag_files))
                    for a in first.argv('PY')]
