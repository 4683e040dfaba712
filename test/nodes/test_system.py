"""Process supervision pieces that need no ROS: domain choice, shared-memory leftovers, node commands."""
from __future__ import annotations

import fcntl
import os
import random

from pathlib import Path

import pytest

from hydro_sync_nodes.nodes.system import (
    _stale_shm_ports,
    clean_stale_shm,
    free_domain_id,
    node_command,
    ros_env,
    run_system,
)

REPO = Path(__file__).resolve().parents[2]


def test_clean_stale_shm_removes_only_unlocked_segments(tmp_path):
    for name in ('fastrtps_live', 'fastrtps_dead', 'fastrtps_port7911', 'fastrtps_port7913'):
        (tmp_path / name).write_bytes(b'x')
    for name in ('fastrtps_live_el', 'fastrtps_dead_el', 'fastrtps_port7911_el', 'sem.fastrtps_port7913_mutex',
                 'other_file'):
        (tmp_path / name).write_bytes(b'')
    fd = os.open(tmp_path / 'fastrtps_live_el', os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # "owned" by a live process
        assert _stale_shm_ports(2, tmp_path)  # 7911 and 7913 are ports of domain 2
        assert clean_stale_shm(tmp_path) == 6
    finally:
        os.close(fd)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['fastrtps_live', 'fastrtps_live_el', 'other_file']
    assert not _stale_shm_ports(2, tmp_path)


def test_free_domain_id_is_in_range_and_random():
    rng = random.Random(3)
    ids = {free_domain_id(rng) for _ in range(10)}
    assert all(1 <= d <= 101 for d in ids) and len(ids) > 1


def test_node_command_and_environment(tmp_path):
    argv = node_command('follower', tmp_path / 'c.yaml', 'realtime', follower=2, params={'wait_budget': 0.5})
    assert argv[1:3] == ['-m', 'hydro_sync_nodes.nodes.follower'] and '--ros-args' in argv
    assert not any('use_sim_time' in a for a in argv)
    for p in (f'scenario:={tmp_path / "c.yaml"}', 'mode:=realtime', 'follower:=2',
              'wait_budget:=0.5'):
        assert p in argv
    env = ros_env(17, base={'ROS_LOCALHOST_ONLY': '1', 'PATH': '/bin'}, profiles=tmp_path / 'p.xml')
    assert env['ROS_DOMAIN_ID'] == '17' and env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert 'ROS_LOCALHOST_ONLY' not in env and env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(tmp_path / 'p.xml')
    mine = ros_env(17, base={'FASTDDS_DEFAULT_PROFILES_FILE': '/etc/x.xml'}, profiles=tmp_path / 'p.xml')
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in mine  # a profile the user chose wins
    assert 'FASTDDS_BUILTIN_TRANSPORTS' not in env
    hosts = ros_env(17, base={}, discovery_range='SUBNET', udp_only=True)
    assert hosts['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET' and hosts['FASTDDS_BUILTIN_TRANSPORTS'] == 'UDPv4'
    with pytest.raises(ValueError, match='unknown discovery range'):
        ros_env(17, base={}, discovery_range='EVERYWHERE')


def test_a_launch_prefix_must_name_a_node_of_the_run(tmp_path):
    from hydro_sync_nodes.engine.scenario import load_scenario

    sc = load_scenario(REPO / 'config' / 'scenarios' / 's0_step_disturbances.yaml')
    with pytest.raises(ValueError, match='launch_prefix names no process of this run: follower_4'):
        run_system(sc, tmp_path / 'bag', launch_prefix={'follower_4': ['nice']})
    assert not (tmp_path / 'bag').exists()


def test_the_composed_process_rejects_bad_names_in_one_line():
    import subprocess
    import sys

    for words, why in (([], 'give the node names'), (['follower_1', 'x'], "unknown node name 'x'"),
                       (['leader', 'leader'], 'node leader is given twice'), (['follower_0'], "'follower_0'"),
                       (['follower_01'], "'follower_01'")):
        proc = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.nodes.composed', *words, '--ros-args', '-p',
                               'scenario:=/nonexistent.yaml'], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith('hydro_sync_nodes: error: composed: ') and why in lines[0]


def test_process_layouts_keep_the_recorder_apart():
    from hydro_sync_nodes.nodes.system import process_groups, process_name

    assert process_groups(3) == [['recorder'], ['plant'], ['leader'], ['follower_1'], ['follower_2'], ['follower_3']]
    assert process_groups(3, 'followers') == [['recorder'], ['plant'], ['leader'], ['follower_1', 'follower_2',
                                                                                   'follower_3']]
    assert process_groups(2, 'control') == [['recorder'], ['plant', 'leader', 'follower_1', 'follower_2']]
    assert [process_name(g) for g in process_groups(5, followers_per_process=2)] == [
        'recorder', 'plant', 'leader', 'followers_1-2', 'followers_3-4', 'follower_5']
    assert process_name(['plant', 'leader', 'follower_1']) == 'control'
    with pytest.raises(ValueError, match='unknown layout'):
        process_groups(3, 'everything')
    with pytest.raises(ValueError, match='followers_per_process must be >= 1'):
        process_groups(3, followers_per_process=0)
