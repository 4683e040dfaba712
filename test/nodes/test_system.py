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
    with pytest.raises(ValueError, match='launch_prefix names no node of this run: follower_4'):
        run_system(sc, tmp_path / 'bag', launch_prefix={'follower_4': ['nice']})
    assert not (tmp_path / 'bag').exists()


def test_the_followers_process_rejects_bad_numbers_in_one_line():
    import subprocess
    import sys

    for words, why in (([], 'give the follower numbers'), (['1', 'x'], "integers >= 1, got 'x'"),
                       (['2', '2'], 'follower 2 is given twice'), (['0'], "got '0'")):
        proc = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.nodes.followers', *words, '--ros-args', '-p',
                               'scenario:=/nonexistent.yaml'], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith('hydro_sync_nodes: error: followers: ') and why in lines[0]
