"""Runs against an external plant: the project's plant started on its own (hardware_sim), not paced by the run."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hydro_sync_nodes.bag import read_run
from hydro_sync_nodes.bag.verify import verify_bag
from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.engine.hardware import HardwareSpec, StateMap, safe_command
from hydro_sync_nodes.evaluation.scoring.bagtrace import trace_from_bag
from hydro_sync_nodes.evaluation.scoring.score import score_trace
from hydro_sync_nodes.nodes import graph_spec
from hydro_sync_nodes.nodes.hardware_sim import parse_silence
from hydro_sync_nodes.nodes.node_set import node_set, prepare_run
from hydro_sync_nodes.nodes.system import ProcessGroup, clean_stale_shm, free_domain_id, ros_env

HW_NAMES = {'arm_1/cylinder': 'boom_1', 'arm_2/cylinder': 'boom_2', 'arm_3/cylinder': 'boom_3'}
STATE_TIMEOUT = 0.1


@pytest.fixture(autouse=True)
def _remove_what_killed_processes_leave():
    yield
    clean_stale_shm()


# ---------------------------------------------------------------------------------------------- no ROS


def test_the_hardware_section_is_validated(kit):
    sc = kit.scenario('s0_step_disturbances.yaml', hardware={'joints': HW_NAMES, 'state_timeout': 0.05})
    assert sc.hardware_spec().hardware_name('arm_2/cylinder') == 'boom_2' and sc.hardware_spec().state_timeout == 0.05
    assert kit.scenario('s0_step_disturbances.yaml').hardware is None  # a simulated run's config is unchanged
    with pytest.raises(ConfigError, match=r"hardware\.joints: 'arm_4/cylinder' is not a joint of this run"):
        kit.scenario('s0_step_disturbances.yaml', hardware={'joints': {'arm_4/cylinder': 'x'}})
    with pytest.raises(ConfigError, match="two joints map to the hardware name 'b'"):
        kit.scenario('s0_step_disturbances.yaml', hardware={'joints': {'arm_1/cylinder': 'b', 'arm_2/cylinder': 'b'}})
    with pytest.raises(ConfigError, match=r'hardware\.state_timeout: must be > 0'):
        kit.scenario('s0_step_disturbances.yaml', hardware={'state_timeout': 0})
    with pytest.raises(ConfigError, match=r"hardware: unknown key 'state_timout'"):
        kit.scenario('s0_step_disturbances.yaml', hardware={'state_timout': 0.1})


def test_a_state_is_read_by_the_mapped_names_whatever_their_order():
    spec = HardwareSpec(joints={'arm_1/a': 'hw_a'})
    m = StateMap(['arm_1/a', 'arm_1/b'], ['arm_1/p1'], spec)
    pos, vel, extra = m.read(['other', 'arm_1/b', 'hw_a'], [9.0, 2.0, 1.0], [9.0, 20.0, 10.0])
    assert pos.tolist() == [1.0, 2.0] and vel.tolist() == [10.0, 20.0] and np.isnan(extra).all()
    assert m.read(['arm_1/b'], [2.0], [20.0]) == "joint_states lacks arm_1/a (hardware name 'hw_a')"
    assert 'names but 1 positions' in m.read(['hw_a', 'arm_1/b'], [1.0], [1.0, 2.0])


def test_actuator_states_are_read_by_the_mapped_names():
    spec = HardwareSpec(joints={'arm_1/p1/a': 'hw_p1'})
    m = StateMap(['arm_1/a'], ['arm_1/p1/a', 'arm_1/p2/a'], spec)
    assert m.read_actuators(['arm_1/p2/a', 'hw_p1'], [2.0, 1.0]).tolist() == [1.0, 2.0]
    assert np.isnan(m.read_actuators(['hw_p1'], [1.0])[1]) and np.isnan(m.read_actuators(['hw_p1'], [])).all()


def test_a_command_is_clamped_and_never_leaves_not_finite():
    u, clamped, bad = safe_command(np.array([2.0, -0.5]), 1.0)
    assert u.tolist() == [1.0, -0.5] and clamped and not bad
    u, clamped, bad = safe_command(np.array([np.nan, 0.5]), 1.0)
    assert u.tolist() == [0.0, 0.0] and bad
    u, clamped, bad = safe_command(np.array([5.0]), float('inf'))
    assert u.tolist() == [5.0] and not clamped


def test_the_graph_of_an_external_run_has_the_conductor_and_waits_for_the_hardware(kit):
    topo = kit.scenario('s0_step_disturbances.yaml').topology
    shape = {'plant': 'external', 'interface': 'float64_multi_array'}
    assert graph_spec.node_names(3, 'external') == ['recorder', 'conductor', 'leader', 'follower_1', 'follower_2',
                                                     'follower_3']
    system = graph_spec.system_endpoints(topo, 'direct', **shape)
    assert 'plant' not in system and graph_spec.HARDWARE in system
    expected = graph_spec.expected_matches(topo, 'follower_2', 'direct', **shape)
    assert expected[('sub', 'arm_2/joint_states')] == 1  # the hardware's publisher
    assert expected[('pub', 'arm_2/effort_controller/commands')] == 1  # the hardware's subscriber
    assert ('pub', 'arm_2/command') not in expected
    follower = {(e.direction, e.topic): e for e in graph_spec.endpoints('follower', topo, 1, 'direct', **shape)}
    assert follower[('pub', 'arm_2/effort_controller/commands')].msgtype == 'std_msgs/msg/Float64MultiArray'
    assert follower[('sub', 'arm_2/joint_states')].qos == 'hardware_in'
    recorder = {e.topic for e in system['recorder'] if e.direction == 'sub'}
    assert {'arm_1/joint_states', 'arm_2/joint_states', 'arm_3/joint_states'} <= recorder  # with direct recording


def test_an_external_plant_in_lockstep_or_float64_commands_to_the_simulator_are_one_line(kit, tmp_path):
    config = str(kit.REPO / 'config' / 'scenarios' / 's0_step_disturbances.yaml')
    for extra, text in ((['--plant', 'external'], 'an external plant runs in realtime mode only'),
                        (['--plant', 'external', '--mode', 'lockstep'], 'an external plant runs in realtime mode only'),
                        (['--command-interface', 'float64_multi_array', '--mode', 'realtime'],
                         'float64_multi_array needs an external plant')):
        proc = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'run', config, '--out',
                               str(tmp_path / 'bag'), *extra], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2 and text in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1 and 'Traceback' not in proc.stderr
        assert not (tmp_path / 'bag').exists()


def test_the_node_set_of_an_external_run(kit, tmp_path):
    sc = kit.scenario('s0_step_disturbances.yaml')
    files = prepare_run(sc, tmp_path / 'bag')
    specs = node_set(3, files, mode='realtime', plant='external', command_interface='float64_multi_array')
    assert [s.name for s in specs] == ['recorder', 'conductor', 'leader', 'follower_1', 'follower_2', 'follower_3']
    assert all(s.parameters['plant'] == 'external' and s.parameters['command_interface'] == 'float64_multi_array'
               for s in specs)
    assert specs[1].module == 'hydro_sync_nodes.nodes.conductor'
    plain = node_set(3, files, mode='realtime')
    assert all('plant' not in s.parameters and 'command_interface' not in s.parameters for s in plain)
    with pytest.raises(ValueError, match='realtime mode only'):
        node_set(3, files, mode='lockstep', plant='external')


def test_a_follower_that_did_not_command_its_periods_degrades_the_run():
    from hydro_sync_nodes.nodes.conductor import follower_faults

    assert follower_faults(2, {'computed': 396, 'states': 398}, 0.005, 0.1, 400, 0.01) == []
    lines = follower_faults(2, {'computed': 300, 'states': 310}, 0.005, 0.1, 400, 0.01)
    assert lines == ['follower 2: no command in 100 of 400 periods (25.0 %, tolerance 1 %); it got 310 joint states']
    lines = follower_faults(1, {'computed': 300, 'stale_state_steps': 100, 'stale_episodes': 1, 'zero_commands': 100,
                                'clamped_commands': 4}, 0.005, 0.1, 400, 0.01)
    assert lines == ['follower 1: no fresh joint states for 0.500 s in 1 episode(s) (older than 0.1 s): zero commands '
                     '(100)', 'follower 1: 4 commands clamped to the command range']


def test_silence_is_parsed():
    assert parse_silence('2:5.0:7.5, 1:1', 3) == [(1, 5.0, 7.5), (0, 1.0, float('inf'))]
    for bad in ('4:1:2', '2:x:3', '2:3:1', '2'):
        with pytest.raises(ConfigError, match='silence'):
            parse_silence(bad, 3)


# ---------------------------------------------------------------------------------------------- runs


_RATE_SHORTFALL = re.compile(r'follower \d+: no command in \d+ of \d+ periods \(.*\)|it got \d+ joint states')


def _faults_beyond_rate(status: str) -> list[str]:
    """The faults of a run's status other than the hardware's rate falling short (a loaded machine: hardware_sim,
    Python on a timer, sent fewer states than periods, so its followers had fewer periods to command)."""
    if status == 'completed':
        return []
    assert status.startswith('degraded: '), status
    return [f for f in status.removeprefix('degraded: ').split('; ') if not _RATE_SHORTFALL.fullmatch(f)]


def _external_run(kit, tmp_path: Path, interface: str, *, duration: float, silence: str = '', hardware: dict | None = None,
                  on_started=None, launch_prefix=None, recording: str = 'direct', **run_options):
    """A realtime run against hardware_sim, an independent process on the same domain (started first, stopped
    after the run); returns the scenario, the run's result and hardware_sim's report."""
    # 200 Hz control (the plant integrating at 1 kHz, 5 sub-steps); hardware_sim is Python on a timer beside six
    # other processes on 2 cores, so its states come irregularly now and then: up to 10 % of the periods
    # without a command of their own still complete the run (a follower cannot command without a state)
    sc = kit.scenario('s0_step_disturbances.yaml', duration=duration, dt=0.005, integrator__substeps=5,
                      realtime={'late_tolerance': 0.1},
                      hardware=hardware if hardware is not None else {'state_timeout': STATE_TIMEOUT})
    config = tmp_path / 'hardware.yaml'
    config.write_text(sc.resolved_yaml())
    report = tmp_path / 'hardware_report.json'
    domain = free_domain_id()
    with ProcessGroup() as group:
        hw = group.start('hardware_sim', [sys.executable, '-m', 'hydro_sync_nodes.nodes.hardware_sim', '--ros-args',
                                          '-p', f'scenario:={config}', '-p', f'command_interface:={interface}',
                                          '-p', f'report_file:={report}', *(['-p', f'silence:={silence}'] * bool(silence))],
                         ros_env(domain), tmp_path / 'hardware_sim.log')
        result = kit.distributed(sc, tmp_path / 'bag', mode='realtime', domain_id=domain, plant='external',
                                 command_interface=interface, on_started=on_started, launch_prefix=launch_prefix,
                                 recording=recording, **run_options)
        assert hw.running, (tmp_path / 'hardware_sim.log').read_text()  # nobody but this test stops it
        group.stop([hw])
        log = (tmp_path / 'hardware_sim.log').read_text()
        assert hw.returncode == 0 and 'Exception' not in log, log  # Ctrl-C acted on between callbacks
    return sc, result, json.loads(report.read_text())


@pytest.mark.parametrize(('interface', 'recording'), [('joint_state', 'direct'), ('float64_multi_array', 'direct'),
                                                      ('float64_multi_array', 'topics')])
def test_a_realtime_run_against_an_independent_plant_process_tracks_verifies_and_scores(kit, tmp_path, interface,
                                                                                        recording):
    hardware = {'state_timeout': STATE_TIMEOUT, **({'joints': HW_NAMES} if interface == 'float64_multi_array' else {})}
    sc, result, report = _external_run(kit, tmp_path, interface, duration=2.0, hardware=hardware, recording=recording)
    assert not result.problems and not _faults_beyond_rate(result.status), kit.log_tail(result)
    assert 'plant' not in result.exit_codes and result.exit_codes['conductor'] == 0
    assert verify_bag(result.bag).ok, verify_bag(result.bag).problems
    run = read_run(result.bag)
    assert run.metadata['plant'] == 'external' and run.metadata['command_interface'] == interface
    for i in range(3):
        js = run.followers[i].joint_states
        assert js.names == ((HW_NAMES[f'arm_{i + 1}/cylinder'],) if 'joints' in hardware else (f'arm_{i + 1}/cylinder',))
        assert js.effort.shape[1] == 0 and js.stamps_ns.size > 0  # the joints only, as the hardware sent them
        assert run.followers[i].plant_state.stamps_ns.size == 0
    # every command the follower computed reached the hardware, and the last one it got is the final zero
    stats = json.loads(result.metadata['run_stats'])
    for i in range(3):
        counts = stats['followers'][f'follower_{i + 1}']
        assert report['commands'][i] >= run.followers[i].command.stamps_ns.size > sc.n_steps // 10
        assert report['last_command'][i] == [0.0]
        assert counts['stale_episodes'] == 0 and counts['missing_joint_states'] == 0
        # a command for every state it took (a shortfall in the status is the hardware's, not the follower's)
        assert run.followers[i].command.stamps_ns.size >= counts['states'] - counts['steps_skipped'] > 0, counts
    trace = trace_from_bag(result.bag)
    assert trace.measured and score_trace(trace).measured
    # the arms follow the leader (sin t, at 1 by 1.5 s) from their 0.1-0.2 initial offsets: an arm that did not
    # would be off by about 1 there
    late = trace.t > 1.5
    errors = [float(np.abs(f.position[late, 0] - trace.reference[late, 0]).max()) for f in trace.followers]
    assert max(errors) < 0.08, errors


def test_a_law_that_reads_chamber_pressures_gets_them_from_the_hardware_actuator_states(kit, tmp_path):
    """B0's ARC law on the excavator arm at 500 Hz: the pressures come on arm_1/actuator_states (mapped names)."""
    # RK4 sub-steps of 0.4 ms: offline, the same RMS to 4 decimals as 0.05 ms (20 sub-steps), at 0.3 ms of CPU a
    # period instead of 1.0, so hardware_sim keeps its 500 Hz beside the run on a loaded machine
    sc = kit.scenario('b0_arc_arm.yaml', duration=1.0, dt=0.002, integrator__substeps=5,
                      realtime={'late_tolerance': 0.5}, hardware={'joints': {'arm_1/p1/boom': 'boom_cap'}})
    config = tmp_path / 'hardware.yaml'
    config.write_text(sc.resolved_yaml())
    domain = free_domain_id()
    with ProcessGroup() as group:
        hw = group.start('hardware_sim', [sys.executable, '-m', 'hydro_sync_nodes.nodes.hardware_sim', '--ros-args',
                                          '-p', f'scenario:={config}'], ros_env(domain), tmp_path / 'hardware_sim.log')
        result = kit.distributed(sc, tmp_path / 'bag', mode='realtime', domain_id=domain, plant='external')
        group.stop([hw])
    assert not result.problems and not _faults_beyond_rate(result.status), kit.log_tail(result)
    counts = json.loads(result.metadata['run_stats'])['followers']['follower_1']
    assert counts['nonfinite_commands'] == 0 and counts['states'] > 0, counts  # NaN pressures would give NaN
    run = read_run(result.bag)
    act = run.followers[0].actuator_states
    assert act.stamps_ns.size > 0 and 'boom_cap' in act.names and 'arm_1/p2/stick' in act.names
    assert np.isfinite(act.position).all() and (act.position >= 0).all() and act.position.max() > 1e5  # [Pa]
    u = run.followers[0].command.effort
    assert np.isfinite(u).all() and np.abs(u).max() > 0
    assert verify_bag(result.bag).ok, verify_bag(result.bag).problems
    trace = trace_from_bag(result.bag)
    assert score_trace(trace).measured
    rms = np.sqrt(np.mean((trace.followers[0].position - trace.reference) ** 2))  # over every joint
    still = np.sqrt(np.mean((trace.reference - trace.reference[0]) ** 2))  # an arm that did not move
    # the arm follows: about 0.04 rad RMS here (per joint 0.02-0.06; the offline engine: 0.008-0.022), against
    # 0.18 for one that did not move (NaN pressures give zero commands: the valves stay centred). ARC's gains are
    # tuned for 10 kHz and diverge at 250 Hz offline, so on a loaded machine, where the follower has a state in
    # only half the periods, one joint reached 0.16 and the arm 0.13
    assert rms < still, (rms, still)


def test_a_state_stream_that_stops_gets_only_zero_commands_until_it_returns(kit, tmp_path):
    sc, result, report = _external_run(kit, tmp_path, 'float64_multi_array', duration=2.5, silence='2:0.8:1.6',
                                       hardware={'joints': HW_NAMES, 'state_timeout': STATE_TIMEOUT})
    faults = _faults_beyond_rate(result.status)
    assert len(faults) == 1 and faults[0].startswith('follower 2: no fresh joint states'), kit.log_tail(result)
    run = read_run(result.bag)
    js = run.followers[1].joint_states
    logs = np.sort(js.log_times_ns)
    gap = int(np.argmax(np.diff(logs)))
    stopped, resumed = int(logs[gap]), int(logs[gap + 1])
    assert 0.5e9 < resumed - stopped < 1.0e9  # the 0.8 s silence, as recorded
    cmd = run.followers[1].command
    u = cmd.effort[:, 0]
    # the follower may get the first state back a little before the recorder logs it: 20 ms of the 800 ms
    back = resumed - 20_000_000
    after = (cmd.stamps_ns >= stopped + STATE_TIMEOUT * 1e9 + sc.dt_ns) & (cmd.stamps_ns < back)
    assert after.sum() > 0.5 * (back - stopped - STATE_TIMEOUT * 1e9) / sc.dt_ns  # zero every period
    assert np.all(u[after] == 0.0), cmd.stamps_ns[after][u[after] != 0.0]
    before = cmd.stamps_ns < stopped
    assert np.any(u[before] != 0.0) and np.any(u[cmd.stamps_ns > resumed + 0.1e9] != 0.0)  # commanding again
    counts = json.loads(result.metadata['run_stats'])['followers']['follower_2']
    assert counts['stale_episodes'] == 1 and counts['stale_state_steps'] >= after.sum()
    log = (result.run_dir / 'follower_2.log').read_text()
    assert f'no joint states for {STATE_TIMEOUT:g} s' in log and 'joint states again' in log
    assert verify_bag(result.bag).ok
    score = score_trace(trace_from_bag(result.bag))
    assert score.measured and score.status.startswith('degraded')


def test_a_run_waits_for_a_message_from_the_hardware_on_every_joint_states(kit, tmp_path):
    """Arm 2 never sends a state: its publisher is there, but follower 2 and the recorder have heard nothing on
    it, so they are not ready and the run does not start."""
    sc, result, report = _external_run(kit, tmp_path, 'joint_state', duration=0.5, silence='2:0:inf',
                                       startup_timeout=10.0)
    # whichever start-up timeout fires first ends the run (the conductor's names the nodes not ready, a node's
    # own what it has not heard); the others may end on seeing that before their own
    assert result.status.startswith('failed: ') and ('not ready: ' in result.status or
                                                     'no message from the hardware yet' in result.status), \
        kit.log_tail(result)
    logs = {p.stem: p.read_text() for p in result.run_dir.glob('*.log')}
    ready = {name for name, log in logs.items() if 'ready after' in log}
    assert ready == {'conductor', 'leader', 'follower_1', 'follower_3'}, kit.log_tail(result)
    for name, log in logs.items():
        if 'discovery timed out' in log:
            assert 'sub arm_2/joint_states: no message from the hardware yet' in log, log
    # no follower commanded: the most the hardware got from each is the final zero of its exit
    assert max(report['commands']) <= 1 and report['last_command'] == [[0.0]] * 3, report


_FAILING_FOLLOWER = '''
import sys
from hydro_sync_nodes.nodes import follower
calls = [0]
original = follower.FollowerNode._compute
def failing(self, *args):
    calls[0] += 1
    if calls[0] == 200:
        raise RuntimeError('injected fault in the control step')
    return original(self, *args)
follower.FollowerNode._compute = failing
sys.argv = [sys.argv[3], *sys.argv[4:]]  # after the prefix: python -m MODULE ARGS...
sys.exit(follower.main())
'''


def test_every_exit_path_of_a_follower_sends_a_final_zero_command(kit, tmp_path):
    """SIGINT (follower 2), SIGTERM (follower 3) and an exception in a callback (follower 1), one run."""
    wrapper = tmp_path / 'failing_follower.py'
    wrapper.write_text(_FAILING_FOLLOWER)
    run_dir = tmp_path / 'bag.run'
    report = tmp_path / 'hardware_report.json'
    ended: dict[str, tuple[int, int | None]] = {}

    def signal_when_running(group):
        def watch():
            procs = {p.name: p for p in group.procs}
            end = time.monotonic() + 60.0
            while time.monotonic() < end:
                try:
                    st = json.loads((run_dir / 'status.json').read_text())
                except (OSError, ValueError):
                    st = {}
                if st.get('state') == 'running' and st.get('steps', 0) >= 150:
                    break
                time.sleep(0.02)
            for name, sig in (('follower_2', signal.SIGINT), ('follower_3', signal.SIGTERM)):
                os.killpg(procs[name].popen.pid, sig)
            for name in ('follower_1', 'follower_2', 'follower_3'):
                p = procs[name]
                p.popen.wait(timeout=30)
                ended[name] = (time.monotonic_ns(), p.returncode)
        threading.Thread(target=watch, daemon=True).start()

    # the report is rewritten every 0.1 s: read it once every follower ended and a report came after that
    reports: list[dict] = []

    def read_reports(group):
        signal_when_running(group)

        def poll():
            end = time.monotonic() + 90.0
            while time.monotonic() < end:
                if len(ended) == 3:
                    try:
                        r = json.loads(report.read_text())
                    except (OSError, ValueError):
                        r = {}
                    if r.get('written_ns', 0) > max(t for t, _ in ended.values()) + 0.2e9:
                        reports.append(r)
                        return
                time.sleep(0.05)
        threading.Thread(target=poll, daemon=True).start()

    sc, result, _ = _external_run(kit, tmp_path, 'joint_state', duration=3.0, on_started=read_reports,
                                  launch_prefix={'follower_1': [sys.executable, str(wrapper)]})
    assert len(ended) == 3 and reports, kit.log_tail(result)
    assert ended['follower_1'][1] == 1 and ended['follower_2'][1] == 130 and ended['follower_3'][1] == 130, ended
    r = reports[0]
    assert r['last_command'] == [[0.0], [0.0], [0.0]], r  # the valves centred, each by its follower's last word
    for i, name in enumerate(('follower_1', 'follower_2', 'follower_3')):
        assert r['last_command_ns'][i] <= ended[name][0], 'a command arrived after its follower ended'
        assert 'final command: zero (valve centred)' in (run_dir / f'{name}.log').read_text()
    assert 'injected fault in the control step' in (run_dir / 'follower_1.log').read_text()
