"""``hydrosync run`` and ``scripts/run_system.py``: help and bad input, without starting ROS."""
from __future__ import annotations

import subprocess
import sys


def _run(kit, *args):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=60, cwd=kit.REPO)


def test_run_system_script_shows_help(kit):
    proc = _run(kit, 'scripts/run_system.py', '--help')
    assert proc.returncode == 0 and '--mode {lockstep,realtime}' in proc.stdout and '--domain-id' in proc.stdout


def test_run_command_rejects_bad_input_with_one_line(kit, tmp_path):
    proc = _run(kit, 'scripts/run_system.py', str(tmp_path / 'missing.yaml'), '--out', str(tmp_path / 'o'))
    assert proc.returncode == 2 and proc.stderr.count('hydrosync: error:') == 1, proc.stderr
    proc = _run(kit, 'scripts/run_system.py', 'config/scenarios/s0_step_disturbances.yaml',
                '--out', str(tmp_path / 'o'), '--domain-id', '500')
    assert proc.returncode == 2 and '--domain-id' in proc.stderr
    assert not (tmp_path / 'o').exists()
    proc = _run(kit, 'scripts/run_system.py', 'config/scenarios/s0_step_disturbances.yaml',
                '--out', str(tmp_path / 'o'), '--followers-per-process', '0')
    assert proc.returncode == 2 and '--followers-per-process must be >= 1' in proc.stderr
    assert proc.stderr.count('\n') == 1 and not (tmp_path / 'o').exists()
