"""Each follower subscribes exactly to its own joint_states, its graph neighbours' shared_state and,
iff pinned, the reference: checked on the live ROS graph for a chain and an all-to-all topology."""
from __future__ import annotations

import subprocess
import sys
import time

import pytest

from hydro_sync_nodes.nodes import graph_spec
from hydro_sync_nodes.nodes.system import ProcessGroup, free_domain_id, node_command, ros_env

CONTROL_PLANE = {'/clock', '/' + graph_spec.TOPIC_NODE_STATUS, '/diagnostics', '/parameter_events', '/rosout'}


def _contract(names_and_types):
    return {name: tuple(types) for name, types in names_and_types if name not in CONTROL_PLANE}


@pytest.fixture
def probe(monkeypatch):
    """A node in this process on a fresh domain; yields (node, domain id)."""
    import rclpy

    domain = free_domain_id()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('graph_probe', context=context, start_parameter_services=False)
    try:
        yield node, domain
    finally:
        node.destroy_node()
        context.try_shutdown()


def _graph_of(node, name):
    """Contract topics that node ``name`` subscribes and publishes, or ``None`` if it is not seen yet."""
    if (name, '/') not in node.get_node_names_and_namespaces():
        return None
    try:
        subs = node.get_subscriber_names_and_types_by_node(name, '/')
        pubs = node.get_publisher_names_and_types_by_node(name, '/')
    except Exception:  # noqa: BLE001 - the node vanished from the graph between the two calls
        return None
    return _contract(subs), _contract(pubs)


def _settled_graph(node, name, expected_subs, deadline):
    """The node's endpoints once they equal ``expected_subs`` (or at the deadline), checked again 0.5 s later.

    Graph information arrives piecemeal while a node creates its endpoints, so the test waits
    for the expected picture, then takes a second look to catch anything created after it.
    """
    while time.monotonic() < deadline:
        got = _graph_of(node, name)
        if got is not None and got[0] == expected_subs:
            break
        time.sleep(0.1)
    time.sleep(0.5)
    got = _graph_of(node, name)
    assert got is not None, f'{name} did not appear in the ROS graph'
    return got


@pytest.mark.parametrize('topology', [
    {'preset': 'chain', 'n': 3, 'pinned': 'first'},
    {'preset': 'all_to_all', 'n': 3, 'pinned': 'all'},
], ids=['chain', 'all_to_all'])
def test_followers_subscribe_to_their_neighbours_only(kit, tmp_path, probe, topology):
    node, domain = probe
    sc = kit.scenario('s0_step_disturbances.yaml', topology=topology, controller={'name': 'ftsmc'})
    config = tmp_path / 'config.yaml'
    config.write_text(sc.resolved_yaml())
    env = ros_env(domain)
    with ProcessGroup() as group:
        for i in range(sc.n_followers):  # followers alone: they wait for the plant, so they stay up
            argv = node_command('follower', config, 'lockstep', follower=i + 1, params={'startup_timeout': 60.0})
            group.start(f'follower_{i + 1}', argv, env, tmp_path / f'follower_{i + 1}.log')
        deadline = time.monotonic() + 30.0
        for i in range(sc.n_followers):
            expected = {f'/arm_{i + 1}/joint_states': ('sensor_msgs/msg/JointState',)}
            for j in sc.topology.neighbours(i):
                expected[f'/arm_{j + 1}/shared_state'] = ('trajectory_msgs/msg/JointTrajectory',)
            if sc.topology.local(i).pinned:
                expected['/leader/reference'] = ('trajectory_msgs/msg/JointTrajectory',)
            subs, pubs = _settled_graph(node, f'follower_{i + 1}', expected, deadline)
            assert subs == expected, f'follower {i + 1}'
            assert pubs == {f'/arm_{i + 1}/shared_state': ('trajectory_msgs/msg/JointTrajectory',),
                            f'/arm_{i + 1}/command': ('sensor_msgs/msg/JointState',),
                            f'/arm_{i + 1}/controller_state': ('sensor_msgs/msg/JointState',)}
            declared = {'/' + e.topic for e in graph_spec.endpoints('follower', sc.topology, i)  # relative names
                        if e.direction == 'sub' and '/' + e.topic not in CONTROL_PLANE}
            assert declared == set(expected)
        assert all(p.running for p in group.procs), 'a follower exited early'
    assert not any(p.running for p in group.procs)
    if topology['preset'] == 'chain':
        assert sc.topology.neighbours(0) == (1,) and sc.topology.neighbours(2) == (1,)


REMAPS = ['leader/reference:=leader/setpoint', 'arm_1/command:=/valves/arm_1', 'arm_2/shared_state:=/mesh/arm_2']


def test_remapped_topics_are_the_ones_a_node_uses_on_the_wire(kit, tmp_path, probe):
    node, domain = probe
    sc = kit.scenario('s0_step_disturbances.yaml', controller={'name': 'ftsmc'})
    config = tmp_path / 'config.yaml'
    config.write_text(sc.resolved_yaml())
    argv = node_command('follower', config, 'lockstep', follower=1, params={'startup_timeout': 60.0})
    at = argv.index('--ros-args') + 1
    argv[at:at] = [arg for remap in REMAPS for arg in ('-r', remap)]
    expected = {'/arm_1/joint_states': ('sensor_msgs/msg/JointState',),
                '/leader/setpoint': ('trajectory_msgs/msg/JointTrajectory',)}
    expected.update({('/mesh/arm_2' if j == 1 else f'/arm_{j + 1}/shared_state'): ('trajectory_msgs/msg/JointTrajectory',)
                     for j in sc.topology.neighbours(0)})
    assert sc.topology.local(0).pinned and 1 in sc.topology.neighbours(0)
    with ProcessGroup() as group:
        group.start('follower_1', argv, ros_env(domain), tmp_path / 'follower_1.log')
        subs, pubs = _settled_graph(node, 'follower_1', expected, time.monotonic() + 30.0)
        assert subs == expected
        assert '/valves/arm_1' in pubs and '/arm_1/command' not in pubs


def test_a_remapped_run_records_the_contract_names_and_equals_sim(kit, tmp_path):
    """Remapped, namespaced, with clock and diagnostics kept under the namespace (``--global-topics namespaced``)."""
    sc = kit.scenario('s0_step_disturbances.yaml', duration=0.2, controller={'name': 'ftsmc'})
    config = tmp_path / 'config.yaml'
    config.write_text(sc.resolved_yaml())
    argv = [sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'run', str(config), '--out', str(tmp_path / 'bag'),
            '--recording', 'topics', '--namespace', '/cell_r', '--global-topics', 'namespaced', '--stall-timeout', '5',
            '--timeout', '120', '--quiet']
    proc = subprocess.run(argv + [arg for remap in REMAPS for arg in ('--remap', remap)], capture_output=True,
                          text=True, timeout=180)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    kit.assert_same_messages(kit.offline_bag(sc, tmp_path / 'offline'), tmp_path / 'bag')
    topics = set(kit.raw_messages(tmp_path / 'bag'))
    assert '/cell_r/diagnostics' in topics and all(t.startswith('/cell_r/') for t in topics)


def test_a_bad_remap_is_one_line_and_starts_nothing(tmp_path, repo):
    proc = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'run',
                           str(repo / 'config' / 'scenarios' / 's0_step_disturbances.yaml'), '--out',
                           str(tmp_path / 'bag'), '--remap', 'arm_1/command=valve'], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2 and proc.stderr.strip() == (
        "hydrosync: error: --remap: remap 'arm_1/command=valve' is not FROM:=TO, e.g. "
        'leader/reference:=/cell/reference')
    assert not (tmp_path / 'bag').exists()


@pytest.mark.parametrize(('global_topics', 'expected'), [
    ('absolute', {'/clock', '/cell_c/clock', '/diagnostics'}),
    ('namespaced', {'/cell_c/clock', '/cell_c/diagnostics'}),
])
def test_clock_and_diagnostics_of_a_namespaced_plant(kit, tmp_path, probe, global_topics, expected):
    """By default a namespaced run's clock goes to /clock (where use_sim_time nodes listen; the run's own
    leader paces on the namespaced one) and its diagnostics to /diagnostics; the old places stay an option."""
    node, domain = probe
    config = tmp_path / 'config.yaml'
    config.write_text(kit.scenario('s0_step_disturbances.yaml').resolved_yaml())
    argv = node_command('plant', config, 'lockstep', params={'startup_timeout': 60.0, 'global_topics': global_topics})
    at = argv.index('--ros-args') + 1
    argv[at:at] = ['-r', '__ns:=/cell_c']
    wanted = {'/clock', '/cell_c/clock', '/diagnostics', '/cell_c/diagnostics'}
    with ProcessGroup() as group:  # the plant alone waits for the other nodes, so it stays up
        group.start('plant', argv, ros_env(domain), tmp_path / 'plant.log')
        deadline = time.monotonic() + 30.0
        got: set[str] = set()
        while time.monotonic() < deadline and got != expected:
            try:
                pubs = node.get_publisher_names_and_types_by_node('plant', '/cell_c')
            except Exception:  # noqa: BLE001 - not in the graph yet
                pubs = []
            got = {name for name, _ in pubs} & wanted
            time.sleep(0.1)
        time.sleep(0.5)  # a second look: nothing more appears
        pubs = node.get_publisher_names_and_types_by_node('plant', '/cell_c')
        assert {name for name, _ in pubs} & wanted == expected
        assert group.procs[0].running, 'the plant exited early'
