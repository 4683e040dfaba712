"""``hydrosync score`` as a program: CSV/Markdown/JSON files, cross-bag groups, figures and one-line errors."""
from __future__ import annotations

import copy
import csv
import io
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / 'config' / 'scenarios'
PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'


def _hydrosync(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', *args], capture_output=True,
                          text=True, cwd=REPO, timeout=300)


def _one_error_line(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('hydrosync: error: '), proc.stderr
    assert 'Traceback' not in proc.stderr
    return lines[0]


def _write_bag(path: Path, file: str, duration: float, **changes) -> Path:
    from hydro_sync_nodes.bag.export import write_run
    from hydro_sync_nodes.engine.scenario import _load_with_bases, scenario_from_dict
    from hydro_sync_nodes.engine.simulate import simulate

    data = copy.deepcopy(_load_with_bases(SCENARIOS / file))
    if 'file' in data.get('topology', {}):
        data['topology'] = {'preset': 'all_to_all', 'n': 3}
    data.update(duration=duration, **changes)
    write_run(simulate(scenario_from_dict(data)), path)
    return path


@pytest.fixture(scope='module')
def bags(tmp_path_factory) -> dict[str, Path]:
    """Four short position-stage runs (two seeds of one group) with injections at 0.5 and 1 s, and a B0 run."""
    root = tmp_path_factory.mktemp('score_bags')
    common = {'disturbance': {'kind': 'steps', 'times': [0.5, 1.0], 'levels': [0.0, 0.8, -0.8]},
              'metrics': {'follower': 1, 'eps': 0.025, 't_w': 0.2, 't_d': 0.5, 'st2_all': False}}
    noisy = {'name': 'SN', 'nonideal': {'saturation': 2.0, 'rate_limit': 200.0, 'noise_position': 1e-3}}
    out = {
        'ftsmc0': _write_bag(root / 'ftsmc0', 's0_step_disturbances.yaml', 1.5, **common),
        'etasmc0': _write_bag(root / 'etasmc0', 's0_step_disturbances.yaml', 1.5, controller={'name': 'etasmc'},
                              **common),
        'sn_ftsmc1': _write_bag(root / 'sn_ftsmc1', 's0_step_disturbances.yaml', 1.5, seed=1, **common, **noisy),
        'sn_ftsmc2': _write_bag(root / 'sn_ftsmc2', 's0_step_disturbances.yaml', 1.5, seed=2, **common, **noisy),
        'sn_pid1': _write_bag(root / 'sn_pid1', 's0_step_disturbances.yaml', 1.5, seed=1,
                              controller={'name': 'pid'}, **common, **noisy),
    }
    out['b0'] = _write_bag(root / 'b0', 'b0_arc_arm.yaml', 0.05)
    return out


def _read_csv(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    text = path.read_text(encoding='utf-8')
    reader = csv.DictReader(io.StringIO(text))
    return list(reader.fieldnames or []), list(reader)


def _num(cell: str) -> float:
    return math.nan if cell in ('', 'nan') else float(cell)


@pytest.fixture(scope='module')
def scored(bags, tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp('score_out')
    names = ['ftsmc0', 'etasmc0', 'sn_ftsmc1', 'sn_ftsmc2', 'sn_pid1']
    proc = _hydrosync('score', *(str(bags[n]) for n in names), '--csv', str(out / 's.csv'), '--md',
                      str(out / 's.md'), '--json', str(out / 's.json'))
    assert proc.returncode == 0, proc.stderr
    return {'proc': proc, 'out': out, 'names': names}


def test_csv_has_one_row_per_bag_and_follower_in_the_stable_column_order(scored, bags):
    from hydro_sync_nodes.evaluation.scoring.score_tables import FOLLOWER_COLUMNS

    columns, rows = _read_csv(scored['out'] / 's.csv')
    assert tuple(columns) == FOLLOWER_COLUMNS
    assert [(r['bag'], r['follower']) for r in rows] == [(str(bags[n]), str(i)) for n in scored['names']
                                                          for i in (1, 2, 3, 'mean', 'worst')]
    runs = json.loads((scored['out'] / 's.json').read_text())['runs']
    for r in rows:
        if r['follower'] in ('mean', 'worst'):  # the run's mean over followers and its worst follower
            run = next(x for x in runs if x['source'] == r['bag'])
            assert float(r['rmse']) == run[r['follower']]['rmse']
            continue
        run = next(x for x in runs if x['source'] == r['bag'])
        f = run['followers'][r['follower']]
        d = run['follower_details'][r['follower']]
        assert float(r['rmse']) == f['rmse']  # repr round trip: the CSV holds the exact value
        assert float(r['chattering']) == d['chattering']
        assert r['st2_per_injection'] == ';'.join('nan' if v is None else repr(v) for v in f['st2_per_injection'])
    by_bag = {r['bag']: r for r in rows if r['follower'] == '1'}
    assert by_bag[str(bags['ftsmc0'])]['saturation_share'] == ''  # no saturation: not applicable
    assert by_bag[str(bags['ftsmc0'])]['events'] == '' and float(by_bag[str(bags['etasmc0'])]['events']) > 0
    assert 0.0 < float(by_bag[str(bags['sn_ftsmc1'])]['saturation_share']) <= 1.0
    assert by_bag[str(bags['ftsmc0'])]['injection_times'] == '0.5;1.0'


def test_cross_bag_groups_mean_std_and_ranks_match_the_run_rows(scored):
    from hydro_sync_nodes.evaluation.scoring.score_tables import GROUP_ID_COLUMNS
    from hydro_sync_nodes.evaluation.scoring.group import GROUP_METRICS

    columns, rows = _read_csv(scored['out'] / 's_groups.csv')
    assert tuple(columns) == (*GROUP_ID_COLUMNS, *GROUP_METRICS)
    runs = [r for r in rows if r['stat'] == 'run']
    assert len(runs) == 5
    group = [r for r in runs if (r['scenario'], r['controller']) == ('SN', 'ftsmc')]
    assert [r['seed'] for r in group] == ['1', '2']
    mean = next(r for r in rows if r['stat'] == 'mean' and (r['scenario'], r['controller']) == ('SN', 'ftsmc'))
    std = next(r for r in rows if r['stat'] == 'std' and (r['scenario'], r['controller']) == ('SN', 'ftsmc'))
    for k in ('rmse', 'energy_u2', 'chattering', 'saturation_share', 'sync_rms', 'peak_error'):
        vals = np.array([_num(r[k]) for r in group])
        assert _num(mean[k]) == pytest.approx(np.mean(vals), rel=1e-12), k
        assert _num(std[k]) == pytest.approx(np.std(vals, ddof=1), rel=1e-9), k
    assert mean['n'] == '2' and mean['seed'] == '1;2'
    ranks = {(r['scenario'], r['controller']): r for r in rows if r['stat'] == 'rank_lower_is_better'}
    for scenario in ('S0', 'SN'):
        means = {c: _num(r['rmse']) for r in rows if r['stat'] == 'mean' and r['scenario'] == scenario
                 for c in [r['controller']]}
        order = sorted(means, key=means.get)
        assert [int(ranks[(scenario, c)]['rmse']) for c in order] == [1, 2]
        assert ranks[(scenario, order[0])]['events'] == ''  # not ranked
    data = json.loads((scored['out'] / 's.json').read_text())
    cross = data['cross_bag']
    assert len(cross['rows']) == 5 and len(cross['groups']) == 4
    assert cross['rank_directions']['st2'] == 'lower is better'
    assert {'saturation_share', 'chattering', 'pressure_peak', 'rank', 'group_std'} <= set(data['definitions'])


def test_text_and_markdown_show_details_pairs_and_the_cross_bag_table(scored):
    out = scored['proc'].stdout
    assert 'RMSE' in out and 'sat.share' in out and 'sync pair 1-2' in out
    assert 'per injection t_j [s]: 0.5  1' in out
    assert 'cross-bag table' in out and 'rank' in out and 'lower is better' in out
    assert 'no actuator saturation' in out
    md = (scored['out'] / 's.md').read_text()
    for heading in ('## Scores per bag and follower', '## Synchronization per follower pair', '## Runs',
                    '## Groups: mean ± std over seeds', '## Ranks within each scenario'):
        assert heading in md
    assert '| rmse (lower) | rmse_transient (lower) | rmse_recovery (lower) | st1 (lower) |' in md


def test_files_are_identical_when_scored_again(scored, bags, tmp_path):
    proc = _hydrosync('score', *(str(bags[n]) for n in scored['names']), '--csv', str(tmp_path / 's.csv'),
                      '--md', str(tmp_path / 's.md'), '--group')
    assert proc.returncode == 0, proc.stderr
    for name in ('s.csv', 's_groups.csv', 's.md'):
        assert (tmp_path / name).read_text() == (scored['out'] / name).read_text(), name
    assert 'follower       RMSE' not in proc.stdout and 'cross-bag table' in proc.stdout


def _assert_png(path: Path, min_bytes: int = 15_000) -> None:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, path
    assert len(data) > min_bytes, (path, len(data))
    width, height = int.from_bytes(data[16:20], 'big'), int.from_bytes(data[20:24], 'big')
    assert width >= 600 and height >= 250, (path, width, height)


def test_plot_writes_every_figure_of_every_bag_and_the_overlay(bags, tmp_path):
    out = tmp_path / 'png'
    proc = _hydrosync('score', str(bags['etasmc0']), str(bags['b0']), '--plot', str(out))
    assert proc.returncode == 0, proc.stderr
    expected = {f'{b}_{kind}.png' for b in ('etasmc0', 'b0') for kind in ('positions', 'errors', 'inputs',
                                                                           'diagnostics')}
    expected |= {'b0_pressures.png', 'overlay_errors.png'}
    assert {p.name for p in out.iterdir()} == expected
    for path in out.iterdir():
        _assert_png(path)
    assert '10 figures written' in proc.stderr


def test_explain_prints_every_definition():
    from hydro_sync_nodes.evaluation.scoring.score_tables import definitions

    proc = _hydrosync('score', '--explain')
    assert proc.returncode == 0
    for key in definitions():
        assert f'{key}:\n' in proc.stdout, key


def test_bad_inputs_exit_2_with_one_line_naming_the_problem(bags, tmp_path):
    from hydro_sync_nodes.bag import BagWriter, jazzy_typestore

    text = tmp_path / 'notes.txt'
    text.write_text('not a bag\n')
    empty_dir = tmp_path / 'empty'
    empty_dir.mkdir()
    partial = tmp_path / 'partial'
    with BagWriter(partial, typestore=jazzy_typestore()) as w:
        w.add_topic('/leader/reference', 'trajectory_msgs/msg/JointTrajectory')
    assert 'notes.txt' in _one_error_line(_hydrosync('score', str(text)))
    assert 'empty' in _one_error_line(_hydrosync('score', str(empty_dir)))
    assert '/arm_' in _one_error_line(_hydrosync('score', str(partial)))
    # a bad bag after a good one: nothing is written
    line = _one_error_line(_hydrosync('score', str(bags['ftsmc0']), str(partial), '--csv', str(tmp_path / 'x.csv')))
    assert 'partial' in line and not (tmp_path / 'x.csv').exists()
    assert '--plot' in _one_error_line(_hydrosync('score', str(bags['ftsmc0']), '--plot', str(text)))
