"""Faults: a dead follower (lockstep and realtime), a dead recorder, Ctrl-C. Nothing hangs, the bag says what happened."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hydro_sync_nodes.bag import read_run
from hydro_sync_nodes.nodes.plant import WINDOW_DIRECT
from hydro_sync_nodes.nodes.qos import DEADLINE_PERIODS
from hydro_sync_nodes.nodes.system import clean_stale_shm

RECORDER_WINDOW = WINDOW_DIRECT  # the plant's default lead on the recorder with direct recording (run_system's)


@pytest.fixture(autouse=True)
def _remove_what_killed_processes_leave():
    """Processes killed here leave Fast DDS segments in /dev/shm; remove them once all are stopped."""
    yield
    clean_stale_shm()


def _plant_status(run_dir: Path) -> dict:
    """The plant's latest status file of a run (empty while it is not written yet)."""
    try:
        return json.loads((run_dir / 'status.json').read_text())
    except (OSError, ValueError):
        return {}


def _kill_when(run_dir: Path, name: str, steps: int, killed: dict, timeout: float = 60.0):
    """Start a thread that SIGKILLs node ``name`` once the plant reports ``steps`` steps."""

    def watch(group):
        proc = next(p for p in group.procs if p.name == name)
        end = time.monotonic() + timeout
        while time.monotonic() < end and proc.running:
            st = _plant_status(run_dir)
            if int(st.get('steps', 0) or 0) >= steps:
                os.killpg(proc.popen.pid, signal.SIGKILL)
                killed['at'] = time.monotonic()
                killed['step'] = int(st['steps'])
                return
            time.sleep(0.02)

    return lambda group: threading.Thread(target=watch, args=(group,), daemon=True).start()


def test_lockstep_dead_follower_fails_the_run_with_a_clear_error(kit, tmp_path):
    sc = kit.scenario('s0_step_disturbances.yaml', duration=4.0)
    out = tmp_path / 'dist'
    killed: dict = {}
    result = kit.distributed(sc, out, on_started=_kill_when(out.parent / 'dist.run', 'follower_2', 300, killed))
    assert 'at' in killed, kit.log_tail(result)
    assert time.monotonic() - killed['at'] < 10.0  # liveliness lease 1 s, then the bag is closed
    assert result.status.startswith('failed: follower 2 lost (liveliness'), result.status
    assert not result.ok and result.exit_codes['follower_2'] == -signal.SIGKILL
    assert result.exit_codes['plant'] == 1  # the run failed
    assert all(code == 0 for name, code in result.exit_codes.items() if name not in ('follower_2', 'plant')), \
        kit.log_tail(result)
    # the bag is closed and holds exactly what the offline engine computes, up to where the run stopped:
    # every step the live nodes published before the kill; of the killed follower's own topics what reached
    # the recorder before it died (the plant runs at most recorder_window steps ahead of the recorder)
    offline = kit.offline_bag(sc, tmp_path / 'offline')
    assert kit.assert_same_messages(offline, out, prefix_only=True) > 0
    counts = kit.topic_counts(out)
    own = {f'/arm_2/{leaf}' for leaf in ('shared_state', 'command', 'controller_state')}
    assert min(n for t, n in counts.items() if t not in own) >= killed['step'], counts
    assert min(counts[t] for t in own) >= killed['step'] - RECORDER_WINDOW, counts
    assert read_run(out).complete
    assert 'follower 2 lost' in (result.run_dir / 'plant.log').read_text()


def test_realtime_dead_follower_gets_its_valve_centred(kit, tmp_path):
    # 100 Hz control (plant integrates at 1 kHz inside): a rate a loaded 2-core machine sustains in realtime
    sc = kit.scenario('s0_step_disturbances.yaml', duration=4.0, dt=0.01, integrator__substeps=10)
    out = tmp_path / 'dist'
    killed: dict = {}
    result = kit.distributed(sc, out, mode='realtime',
                             on_started=_kill_when(out.parent / 'dist.run', 'follower_2', 150, killed))
    assert 'at' in killed, kit.log_tail(result)
    assert result.status.startswith('degraded: ') and 'follower 2 lost' in result.status, result.status
    assert not result.ok and result.exit_codes['follower_2'] == -signal.SIGKILL
    faults = json.loads(result.metadata['faults'])
    assert any('follower 2 lost' in f for f in faults)
    stats = json.loads(result.metadata['run_stats'])['plant']
    assert stats['steps'] == sc.n_steps
    assert stats['centred'][1] > 0.4 * sc.n_steps  # centred from its deadline on
    assert max(stats['centred'][0], stats['centred'][2]) < 0.25 * sc.n_steps, stats['centred']
    run = read_run(out)
    applied = run.followers[1].plant_state.effort[:, 0]
    lost_at = killed['step'] + int(1.5 / sc.dt)  # liveliness lease (1 s) plus margin
    assert np.all(applied[lost_at:] == 0.0), 'the dead arm must have its valve centred'
    assert np.any(applied[:killed['step']] != 0.0)
    for live in (0, 2):  # the others kept commanding
        assert run.followers[live].command.stamps_ns.shape[0] > 0.5 * sc.n_steps
        assert np.any(run.followers[live].plant_state.effort[lost_at:, 0] != 0.0)
    assert 'follower 2 lost (liveliness)' in (result.run_dir / 'plant.log').read_text()


def test_killed_recorder_leaves_a_readable_prefix_and_nothing_running(kit, tmp_path):
    sc = kit.scenario('s0_step_disturbances.yaml', duration=4.0)
    out = tmp_path / 'dist'
    killed: dict = {}
    result = kit.distributed(sc, out, on_started=_kill_when(out.parent / 'dist.run', 'recorder', 600, killed))
    assert 'at' in killed, kit.log_tail(result)
    assert time.monotonic() - killed['at'] < 15.0  # the others are stopped soon after
    assert not result.ok and result.status.startswith('unknown: the recorder did not close the bag')
    offline = kit.offline_bag(sc, tmp_path / 'offline')
    recovered = kit.assert_same_messages(offline, out, allow_truncated=True, prefix_only=True)
    assert recovered >= 200 * 19, recovered  # complete chunks survive the crash
    assert not read_run(out, allow_truncated=True).complete
    # the user's path: recover, then score the recovered bag
    fixed = tmp_path / 'recovered'
    rec = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'bag', 'recover', str(out), '--out',
                          str(fixed)], capture_output=True, text=True, timeout=60)
    assert rec.returncode == 0, rec.stdout + rec.stderr
    assert read_run(fixed).complete
    assert kit.assert_same_messages(offline, fixed, prefix_only=True) == recovered
    carried = read_run(fixed).metadata  # the provisional record written when the bag opened
    assert carried['status'] == 'unknown: the recorder did not close the bag' and 'recovered_from' in carried
    assert carried['config_yaml'] == sc.resolved_yaml() and carried['engine'] == 'distributed'
    score = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'score', str(fixed), '--json',
                            str(tmp_path / 'score.json')], capture_output=True, text=True, timeout=60)
    assert score.returncode == 0, score.stdout + score.stderr
    scored = json.loads((tmp_path / 'score.json').read_text())
    runs = scored if isinstance(scored, list) else scored.get('runs', [scored])
    rmse = runs[0]['followers']['1']['rmse']
    assert rmse is not None and 0.0 < rmse < 1.0


def test_ctrl_c_stops_every_node_and_the_bag_says_so(kit, tmp_path):
    out = tmp_path / 'dist'
    run_dir = tmp_path / 'dist.run'
    proc = subprocess.Popen(
        [sys.executable, str(kit.REPO / 'scripts' / 'run_system.py'), str(kit.REPO / 'config/scenarios/s0_step_disturbances.yaml'),
         '--out', str(out), '--duration', '10', '--stall-timeout', '5'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=kit.REPO, start_new_session=True)
    try:
        end = time.monotonic() + 60.0
        steps = 0
        # the plant runs at most recorder_window steps ahead of the recorder, so 300 + that many plant steps mean
        # the recorder holds at least 300 complete steps when the interrupt arrives
        while time.monotonic() < end and proc.poll() is None and steps < 300 + RECORDER_WINDOW:
            steps = max(steps, int(_plant_status(run_dir).get('steps', 0) or 0))
            time.sleep(0.05)
        assert steps >= 300 + RECORDER_WINDOW, 'the run did not start'
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, stdout + stderr
    assert f'bag: {out}' in stdout
    leftovers = subprocess.run(['pgrep', '-f', str(run_dir / 'config.yaml')], capture_output=True, text=True)
    assert leftovers.stdout.strip() == ''
    run = read_run(out)
    assert run.complete and run.metadata['status'].startswith('stopped: interrupted'), run.metadata.get('status')
    sc = kit.scenario('s0_step_disturbances.yaml', duration=10.0)
    offline = kit.offline_bag(sc, tmp_path / 'offline')
    assert kit.assert_same_messages(offline, out, prefix_only=True) >= 300 * 19


def test_lockstep_dead_plant_ends_every_node_and_closes_the_bag(kit, tmp_path):
    sc = kit.scenario('s0_step_disturbances.yaml', duration=4.0)
    out = tmp_path / 'dist'
    killed: dict = {}
    result = kit.distributed(sc, out, on_started=_kill_when(out.parent / 'dist.run', 'plant', 300, killed))
    assert 'at' in killed, kit.log_tail(result)
    assert time.monotonic() - killed['at'] < 15.0
    # direct recording: the recorder sees the plant's process end as its record link closing
    assert result.status.startswith('failed: the plant was lost (its record link closed)'), result.status
    assert result.exit_codes['plant'] == -signal.SIGKILL and result.exit_codes['recorder'] == 0
    for i in (1, 2, 3):
        assert result.exit_codes[f'follower_{i}'] == 1
        assert 'lost the plant' in (result.run_dir / f'follower_{i}.log').read_text()
    offline = kit.offline_bag(sc, tmp_path / 'offline')
    assert kit.assert_same_messages(offline, out, prefix_only=True) > 250 * 19


def test_realtime_dead_plant_ends_every_node_non_zero_and_the_bag_keeps_its_prefix(kit, tmp_path):
    # realtime followers wait for a lost plant (a cut link heals); the recorder ends the run 3 s after losing it
    sc = kit.scenario('s0_step_disturbances.yaml', duration=6.0, dt=0.01, integrator__substeps=10)
    out = tmp_path / 'dist'
    killed: dict = {}
    result = kit.distributed(sc, out, mode='realtime',
                             on_started=_kill_when(out.parent / 'dist.run', 'plant', 100, killed))
    assert 'at' in killed, kit.log_tail(result)
    assert time.monotonic() - killed['at'] < 15.0
    assert result.status.startswith('failed: the plant was lost'), result.status
    assert not result.ok and result.exit_codes['plant'] == -signal.SIGKILL and result.exit_codes['recorder'] == 0
    for i in (1, 2, 3):
        assert result.exit_codes[f'follower_{i}'] == 1, kit.log_tail(result)
        log = (result.run_dir / f'follower_{i}.log').read_text()
        assert 'lost the plant (liveliness)' in log and 'the run ended while the plant was lost' in log
    run = read_run(out)
    assert run.complete and run.followers[0].plant_state.stamps_ns.shape[0] >= killed['step'] - 5


def test_a_node_that_cannot_start_ends_the_run_at_once(kit, tmp_path):
    sc = kit.scenario('s0_step_disturbances.yaml', duration=1.0)
    start = time.monotonic()
    result = kit.distributed(sc, tmp_path / 'dist', node_params={'leader': {'lookahead_steps': -1}})
    assert time.monotonic() - start < 20.0
    assert not result.ok and result.exit_codes['leader'] == 2
    assert any('lookahead_steps must be >= 0' in p for p in result.problems), result.problems


def test_killed_leader_followers_hold_its_reference_then_centre_their_valves(kit, tmp_path):
    # 100 Hz control (plant integrating at 1 kHz inside), realtime: the run goes on without the leader
    sc = kit.scenario('s0_step_disturbances.yaml', duration=6.0, dt=0.01, integrator__substeps=10)
    out = tmp_path / 'dist'
    killed: dict = {}
    result = kit.distributed(sc, out, mode='realtime',
                             on_started=_kill_when(out.parent / 'dist.run', 'leader', 100, killed))
    assert 'at' in killed, kit.log_tail(result)
    assert result.exit_codes['leader'] == -signal.SIGKILL
    assert all(result.exit_codes[f'follower_{i}'] == 0 for i in (1, 2, 3)), kit.log_tail(result)
    assert result.status.startswith('degraded: ') and 'the leader was lost (liveliness)' in result.status, \
        result.status
    stats = json.loads(result.metadata['run_stats'])
    assert stats['plant']['steps'] == sc.n_steps
    run = read_run(out)
    # liveliness lease (1 s) + leader_timeout (1 s) + margin for a loaded machine: then every valve is centred
    safe_from = killed['step'] + int(3.5 / sc.dt)
    assert safe_from < sc.n_steps - 50
    for i in range(sc.n_followers):
        counts = stats['followers'][f'follower_{i + 1}']
        assert counts['safe_state_steps'] > 0 and counts['reference_held'] + counts['reference_substituted'] > 0
        command = run.followers[i].command.effort[:, 0]
        stamps = run.followers[i].command.stamps_ns // (sc.dt_ns)
        assert np.all(command[stamps >= safe_from] == 0.0), f'follower {i + 1} kept commanding'
        assert np.any(command[stamps < killed['step']] != 0.0)
        assert np.all(run.followers[i].plant_state.effort[safe_from + 5:, 0] == 0.0)
    assert 'lost the leader (liveliness)' in (result.run_dir / 'follower_1.log').read_text()


def test_a_restarted_follower_rejoins_with_fresh_state_and_the_plant_releases_its_valve(kit, tmp_path):
    # 15 s at 100 Hz: a replacement process needs a few seconds to start on a loaded machine
    sc = kit.scenario('s0_step_disturbances.yaml', duration=15.0, dt=0.01, integrator__substeps=10)
    out = tmp_path / 'dist'
    run_dir = out.parent / 'dist.run'
    events: dict = {}

    def kill_then_restart(group):
        def watch():
            proc = next(p for p in group.procs if p.name == 'follower_2')
            end = time.monotonic() + 60.0
            while time.monotonic() < end:
                st = _plant_status(run_dir)
                steps = int(st.get('steps', 0) or 0)
                lost = sum('follower 2 lost' in f for f in st.get('faults', []))
                if 'killed' not in events and steps >= 100:
                    os.killpg(proc.popen.pid, signal.SIGKILL)
                    events['killed'], events['lost_before'] = steps, lost
                if 'killed' in events and 'restarted' not in events and lost > events['lost_before']:
                    new = group.start('follower_2_restarted', proc.argv, proc.env,
                                      run_dir / 'follower_2_restarted.log')
                    events['restarted'] = steps
                    new.popen.wait()  # the starting thread must outlive the child (it dies with its parent thread)
                    return
                time.sleep(0.02)

        threading.Thread(target=watch, daemon=True).start()

    result = kit.distributed(sc, out, mode='realtime', on_started=kill_then_restart)
    assert 'restarted' in events, kit.log_tail(result)
    assert result.exit_codes['follower_2'] == -signal.SIGKILL
    assert result.exit_codes['follower_2_restarted'] == 0, kit.log_tail(result)
    faults = json.loads(result.metadata['faults'])
    assert any('follower 2 lost' in f for f in faults) and any('follower 2 alive again' in f for f in faults)
    run = read_run(out)
    cmd = run.followers[1].command
    steps = cmd.stamps_ns // sc.dt_ns
    back = steps[steps > events['restarted']]
    assert back.size > 0, 'the restarted follower did not command again'
    rejoined = int(back[0])
    assert sc.n_steps - rejoined > 200, f'rejoined only at step {rejoined}'
    assert back.size > 0.8 * (sc.n_steps - rejoined)  # and kept commanding
    last_before = int(steps[steps < rejoined].max())  # the killed process's last command, from the bag
    applied = run.followers[1].plant_state.effort[:, 0]
    gone = applied[last_before + DEADLINE_PERIODS + 5:events['restarted']]  # past its deadline, before the restart
    assert gone.size > 20 and np.all(gone == 0.0), (last_before, events)  # centred while it was gone
    assert np.count_nonzero(applied[rejoined + 50:]) > 0.8 * (sc.n_steps - rejoined - 50)  # released


def test_lockstep_killed_leader_followers_hold_its_reference_then_centre_their_valves(kit, tmp_path):
    # lockstep waits for the reference of each step; once the leader's liveliness is lost it is not waited for
    sc = kit.scenario('s0_step_disturbances.yaml', duration=3.0)
    out = tmp_path / 'dist'
    killed: dict = {}
    result = kit.distributed(sc, out, on_started=_kill_when(out.parent / 'dist.run', 'leader', 300, killed))
    assert 'at' in killed, kit.log_tail(result)
    assert result.exit_codes['leader'] == -signal.SIGKILL
    assert all(result.exit_codes[f'follower_{i}'] == 0 for i in (1, 2, 3)), kit.log_tail(result)
    assert result.status.startswith('degraded: ') and 'the leader was lost (liveliness)' in result.status, \
        result.status
    stats = json.loads(result.metadata['run_stats'])
    assert stats['plant']['steps'] == sc.n_steps, kit.log_tail(result)
    run = read_run(out)
    offline = read_run(kit.offline_bag(sc, tmp_path / 'offline'))
    for i in range(sc.n_followers):
        before = killed['step'] - 5  # deterministic until the leader died: equal to the offline engine
        assert np.array_equal(run.followers[i].command.effort[:before], offline.followers[i].command.effort[:before])
        counts = stats['followers'][f'follower_{i + 1}']
        assert counts['reference_held'] > 0 and counts['safe_state_steps'] > 0, counts
        u = run.followers[i].command.effort[:, 0]
        assert u.shape[0] == sc.n_steps and np.all(u[-counts['safe_state_steps']:] == 0.0)
        assert np.any(u[:killed['step']] != 0.0)
    assert 'lost the leader (liveliness)' in (result.run_dir / 'follower_1.log').read_text()
