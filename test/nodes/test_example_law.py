"""The example plugin law (examples/example_law), installed apart from the project and found through
its entry point: in sim, a distributed lockstep run equal to sim, compare and tune. Every command
runs as a user runs it, in a process of its own with ``PYTHONPATH`` naming the install directory.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from hydro_sync_nodes.bag import read_run

REPO = Path(__file__).resolve().parents[2]
S0 = REPO / 'config' / 'scenarios' / 's0_step_disturbances.yaml'


def _env(example_law_dir: Path) -> dict[str, str]:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(example_law_dir), *filter(None, [env.get('PYTHONPATH')])])
    return env


def hydrosync(example_law_dir: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', *args], capture_output=True, text=True,
                          env=_env(example_law_dir), timeout=timeout, cwd=REPO)


def test_the_project_alone_does_not_know_the_example():
    from hydro_sync_nodes.core.controllers import CONTROLLERS

    assert 'example_pd' not in CONTROLLERS


def test_sim_runs_the_example_law_and_the_bag_scores(example_law_dir, tmp_path):
    proc = hydrosync(example_law_dir, 'sim', str(S0), '--controller', 'example_pd', '--duration', '4', '--out',
                     str(tmp_path / 'pd'))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    run = read_run(tmp_path / 'pd')
    assert run.metadata['controller'] == 'example_pd' and run.metadata['status'] == 'completed'
    proc = hydrosync(example_law_dir, 'score', str(tmp_path / 'pd'), '--json', str(tmp_path / 'score.json'))
    assert proc.returncode == 0, proc.stderr
    score = json.loads((tmp_path / 'score.json').read_text())
    rmse = [f['rmse'] for f in score['runs'][0]['followers'].values()]
    assert len(rmse) == 3 and all(0.0 < r < 0.1 for r in rmse)  # PD with feed-forward tracks (no integral action)


def test_a_distributed_lockstep_run_of_the_example_equals_sim(example_law_dir, tmp_path, kit):
    common = [str(S0), '--controller', 'example_pd', '--duration', '0.25']
    sim = hydrosync(example_law_dir, 'sim', *common, '--out', str(tmp_path / 'sim'))
    assert sim.returncode == 0, sim.stderr
    run = hydrosync(example_law_dir, 'run', *common, '--mode', 'lockstep', '--out', str(tmp_path / 'run'),
                    '--stall-timeout', '5', '--timeout', '120', timeout=180)
    assert run.returncode == 0, run.stdout + run.stderr
    assert read_run(tmp_path / 'run').metadata['controller'] == 'example_pd'
    assert kit.assert_same_messages(tmp_path / 'sim', tmp_path / 'run') > 250 * 19


def test_compare_runs_the_example_beside_ftsmc_in_batches(example_law_dir, tmp_path):
    proc = hydrosync(example_law_dir, 'compare', str(S0), '--controllers', 'ftsmc,example_pd', '--seeds', '2',
                     '--duration', '4', '--out', str(tmp_path / 'cmp'), '--quiet', '--no-bags')
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'no lane form' not in proc.stdout  # the example has one
    rows = json.loads((tmp_path / 'cmp' / 'results.json').read_text())['rows']
    assert sorted({r['controller'] for r in rows}) == ['example_pd', 'ftsmc']
    pd_rows = [r for r in rows if r['controller'] == 'example_pd']
    assert len(pd_rows) == 1 and pd_rows[0]['status'] == 'completed'  # S0 has no noise: one seed
    table = (tmp_path / 'cmp' / 'results.md').read_text()
    assert 'example_pd' in table


def test_tune_tunes_the_gains_the_example_declares(example_law_dir, tmp_path):
    proc = hydrosync(example_law_dir, 'tune', str(S0), '--controllers', 'example_pd', '--budget', '2', '--train-draws', '1',
                     '--duration', '2', '--out', str(tmp_path / 'tuned'), '--quiet')
    assert proc.returncode == 0, proc.stdout + proc.stderr
    gains = (tmp_path / 'tuned' / 'example_pd.yaml').read_text()
    assert 'controller: example_pd' in gains and 'kp:' in gains and 'kd:' in gains


def test_a_broken_plugin_is_one_warning_and_the_other_laws_run(example_law_dir, tmp_path, plugin_site):
    broken = plugin_site(tmp_path / 'broken', 'broken-law', 'controllers', {'broken': 'no_such_module:Law'})
    env = _env(example_law_dir)
    env['PYTHONPATH'] = os.pathsep.join([str(broken), env['PYTHONPATH']])
    proc = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'sim', str(S0), '--controller',
                           'example_pd', '--duration', '0.1', '--out', str(tmp_path / 'pd')], capture_output=True,
                          text=True, env=env, timeout=120, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if 'warning' in line]
    assert warnings == ['hydrosync: warning: entry point broken = no_such_module:Law (group '
                        'hydro_sync_nodes.controllers, package broken-law) failed to import: ModuleNotFoundError: '
                        "No module named 'no_such_module'"]
    proc = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'sim', str(S0), '--controller',
                           'broken', '--out', str(tmp_path / 'b')], capture_output=True, text=True, env=env,
                          timeout=120, cwd=REPO)
    assert proc.returncode == 2 and 'Traceback' not in proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith('hydrosync: error: ') and 'controller.name: entry point broken = no_such_module:Law' in last


def test_a_plugin_plant_runs_in_sim_and_in_distributed_runs_and_draws_as_it_declares(tmp_path, kit, plugin_site):
    site = plugin_site(tmp_path / 'site', 'stiff-cylinder', 'plants', {'stiff_cylinder': 'stiff_cylinder:StiffCylinder'},
                       {'stiff_cylinder': 'from hydro_sync_nodes.core.plants import NormalizedCylinder, PlantDrawing\n\n\n'
                                          'class StiffCylinder(NormalizedCylinder):\n'
                                          "    kind = 'stiff_cylinder'\n\n"
                                          '    def drawing(self):\n'
                                          "        return PlantDrawing('stroke', stroke=(-0.5, 0.5))\n"})
    scenario = tmp_path / 'stiff.yaml'
    scenario.write_text(f'base: {S0}\nname: STIFF\nduration: 0.5\nplant: {{kind: stiff_cylinder, params: {{mass: 2.0}}, '
                        'initial_positions: [0.2, -0.15, 0.1], initial_velocities: [0.0, 0.0, 0.0]}\n')
    proc = hydrosync(site, 'sim', str(scenario), '--out', str(tmp_path / 'bag'))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    run = read_run(tmp_path / 'bag')
    assert 'kind: stiff_cylinder' in run.metadata['config_yaml'] and run.metadata['status'] == 'completed'
    from hydro_sync_nodes.bag.markers import encode_marker_array
    from hydro_sync_nodes.contract import TOPIC_VIZ
    from hydro_sync_nodes.engine.viz import ArmsView

    stamp, first = kit.raw_messages(tmp_path / 'bag')[TOPIC_VIZ][0]
    positions = [[float(f.plant_state.position[0, 0])] for f in run.followers]
    assert first == encode_marker_array(stamp, ArmsView('stroke', 3, stroke=(-0.5, 0.5)).markers(positions))
    # the plant node and the followers (which model it) load it in their own processes too
    for layout in ('per_node', 'control'):
        proc = hydrosync(site, 'run', str(scenario), '--mode', 'lockstep', '--layout', layout, '--out',
                         str(tmp_path / f'run_{layout}'), '--stall-timeout', '5', '--timeout', '120', timeout=180)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert kit.assert_same_messages(tmp_path / 'bag', tmp_path / f'run_{layout}') > 500 * 19


def test_a_law_without_a_lane_form_runs_alone_with_the_same_rows(tmp_path, plugin_site):
    site = plugin_site(tmp_path / 'site', 'alone-law', 'controllers', {'pid_alone': 'alone_law:PidAlone'},
                       {'alone_law': 'from hydro_sync_nodes.core.controllers.pid import PidController\n\n\n'
                                     "class PidAlone(PidController):\n    name = 'pid_alone'\n    lane_form = False\n"})
    s3 = REPO / 'config' / 'scenarios' / 's3_nonideal.yaml'
    proc = hydrosync(site, 'compare', str(s3), '--controllers', 'pid,pid_alone', '--seeds', '3', '--duration', '1',
                     '--out', str(tmp_path / 'cmp'), '--quiet', '--no-bags', '--jobs', '1')
    assert proc.returncode == 0, proc.stdout + proc.stderr
    notes = [line for line in proc.stdout.splitlines() if 'lane form' in line]
    assert notes == ['note: pid_alone has no lane form: its runs ran one by one (batch mode runs the others; '
                     'the rows are the same)']
    rows = json.loads((tmp_path / 'cmp' / 'results.json').read_text())['rows']
    by = {c: [{k: v for k, v in r.items() if k not in ('controller', 'wall_s', 'bag')} for r in rows
              if r['controller'] == c] for c in ('pid', 'pid_alone')}
    assert [r['stat'] for r in by['pid']].count('run') == 3 and by['pid'] == by['pid_alone']  # summary rows too
