"""Secure mode cannot be honoured with these wheels: every ROS entry point refuses it in one line."""
from __future__ import annotations

import subprocess
import sys

import pytest

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.nodes.security import refuse_secure_mode, secure_mode_requested

HYDROSYNC = [sys.executable, '-m', 'hydro_sync_nodes.cli.main']


@pytest.mark.parametrize('env, why', [
    ({'ROS_SECURITY_ENABLE': 'true'}, 'ROS_SECURITY_ENABLE=true'),
    ({'ROS_SECURITY_ENABLE': 'TRUE', 'ROS_SECURITY_STRATEGY': 'Permissive'}, 'ROS_SECURITY_ENABLE=true'),
    ({'ROS_SECURITY_STRATEGY': 'Enforce'}, 'ROS_SECURITY_STRATEGY=Enforce'),
    ({'ROS_SECURITY_ENABLE': 'false', 'ROS_SECURITY_KEYSTORE': '/keys'}, None),
    ({}, None),
])
def test_secure_mode_request_is_detected(env, why):
    assert secure_mode_requested(env) == why
    if why is None:
        refuse_secure_mode(env)
    else:
        with pytest.raises(ConfigError, match='built without DDS-Security'):
            refuse_secure_mode(env)


def _secure_env(tmp_path):
    import os

    env = dict(os.environ)
    env.update({'ROS_SECURITY_ENABLE': 'true', 'ROS_SECURITY_STRATEGY': 'Enforce',
                'ROS_SECURITY_KEYSTORE': str(tmp_path / 'keystore')})
    return env


@pytest.mark.parametrize('argv', [
    ['run', 'config/scenarios/s0_step_disturbances.yaml', '--out', '{tmp}/bag', '--overwrite'],
    ['bag', 'record', '{tmp}/rec', '--duration', '1'],
])
def test_hydrosync_refuses_to_run_insecurely(kit, tmp_path, argv):
    (tmp_path / 'bag').mkdir()  # --overwrite must not remove anything before the refusal
    (tmp_path / 'bag' / 'keep').write_text('x')
    args = [a.replace('{tmp}', str(tmp_path)) for a in argv]
    proc = subprocess.run([*HYDROSYNC, *args], capture_output=True, text=True, cwd=kit.REPO, timeout=60,
                          env=_secure_env(tmp_path))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('hydrosync: error: secure mode was requested'), proc.stderr
    assert (tmp_path / 'bag' / 'keep').exists() and not (tmp_path / 'rec').exists()


def test_a_node_started_directly_refuses_too(kit, tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.nodes.leader', '--ros-args', '-p',
                           f'scenario:={kit.REPO / "config/scenarios/s0_step_disturbances.yaml"}'],
                          capture_output=True, text=True, timeout=60, env=_secure_env(tmp_path))
    assert proc.returncode == 2 and 'secure mode was requested' in proc.stderr, proc.stderr
