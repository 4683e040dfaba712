"""A metric added by another package (one table entry and its function) in every table the scorer and compare print."""
from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.metrics import Metric

REPO = Path(__file__).resolve().parents[2]
S0 = REPO / 'config' / 'scenarios' / 's0_step_disturbances.yaml'

MAE_PLUGIN = '''
import numpy as np

from hydro_sync_nodes.core.metrics import FollowerSeries, Metric


def mean_abs_error(s: FollowerSeries) -> float:
    return float(np.mean(np.linalg.norm(s.e, axis=1)))


MEAN_ABS_ERROR = Metric({name!r}, label='MAE', unit='[e]', format='.5f', direction='lower',
                        help='mean of |e| over the run, mean over followers',
                        definition='Mean absolute tracking error (1/K) * sum_k |e_k|. Unit: that of e.',
                        compute={function}{views})
'''


@pytest.fixture
def mae_site(plugin_site):
    """``make(root, name=, function=, views=)``: the MAE plugin installed at ``root`` (returned)."""
    def make(root: Path, name: str = 'mean_abs_error', function: str = 'mean_abs_error', views: str = '') -> Path:
        return plugin_site(root, 'mae-metric', 'metrics', {name: 'mae_metric:MEAN_ABS_ERROR'},
                           {'mae_metric': MAE_PLUGIN.format(name=name, function=function, views=views)})
    return make


def _hydrosync(site: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join([str(site), os.environ.get('PYTHONPATH', '')])}
    return subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', *args], capture_output=True,
                          text=True, cwd=REPO, env=env, timeout=300)


def _one_error_line(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('hydrosync: error: ') and 'Traceback' not in proc.stderr, proc.stderr
    return lines[0]


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    """A 1 s S0 run in memory and its bag."""
    from hydro_sync_nodes.bag.export import write_run
    from hydro_sync_nodes.engine.scenario import _load_with_bases, scenario_from_dict
    from hydro_sync_nodes.engine.simulate import simulate

    log = simulate(scenario_from_dict({**_load_with_bases(S0), 'duration': 1.0}, str(S0), S0.parent))
    bag = tmp_path_factory.mktemp('metric_plugin') / 'bag'
    write_run(log, bag)
    return log, bag


def _expected_mae(log) -> list[float]:
    """The metric worked out here from the run in memory (S0 has no formation offsets)."""
    return [float(np.mean(np.abs(f.true_position[:, 0] - log.reference_position[:, 0]))) for f in log.followers]


def test_an_added_metric_is_in_the_score_tables_and_explain_and_a_broken_one_is_one_warning(run, tmp_path, mae_site,
                                                                                           plugin_site):
    log, bag = run
    site = mae_site(tmp_path / 'site')
    plugin_site(site, 'broken-metric', 'metrics', {'broken': 'broken_metric:M'},
                {'broken_metric': 'import no_such_module_here\n'})
    out = tmp_path / 'score'
    proc = _hydrosync(site, 'score', str(bag), '--json', f'{out}.json', '--csv', f'{out}.csv', '--md', f'{out}.md')
    assert proc.returncode == 0, proc.stderr
    assert [line for line in proc.stderr.splitlines() if 'warning' in line] == [
        'hydrosync: warning: entry point broken = broken_metric:M (group hydro_sync_nodes.metrics, package '
        "broken-metric) failed to import: ModuleNotFoundError: No module named 'no_such_module_here'"]
    expected = _expected_mae(log)
    scored = json.loads(Path(f'{out}.json').read_text())
    record = scored['runs'][0]
    assert [record['followers'][str(i)]['mean_abs_error'] for i in (1, 2, 3)] == pytest.approx(expected, rel=1e-12)
    assert record['mean']['mean_abs_error'] == pytest.approx(np.mean(expected), rel=1e-12)
    assert record['worst']['mean_abs_error'] == pytest.approx(max(expected), rel=1e-12)
    assert scored['definitions']['mean_abs_error'].startswith('Mean absolute tracking error')
    rows = list(csv.DictReader(open(f'{out}.csv', newline='')))
    assert [r['follower'] for r in rows] == ['1', '2', '3', 'mean', 'worst']
    assert [float(r['mean_abs_error']) for r in rows] == pytest.approx([*expected, np.mean(expected), max(expected)],
                                                                       rel=1e-12)
    md = Path(f'{out}.md').read_text(encoding='utf-8')
    assert 'mean_abs_error |' in md and f'| {np.mean(expected):.6g} |' in md
    header = proc.stdout.splitlines()[1]
    assert header.split()[-1] == 'MAE' and f'{np.mean(expected):.5f}' in proc.stdout
    proc = _hydrosync(site, 'score', '--explain')
    assert proc.returncode == 0, proc.stderr
    assert 'mean_abs_error:\n  Mean absolute tracking error (1/K) * sum_k |e_k|. Unit: that of e.' in proc.stdout
    assert 'chattering and mean_abs_error (the ranked metrics)' in proc.stdout


def test_compare_report_and_the_cross_bag_table_carry_an_added_metric(tmp_path, mae_site):
    site = mae_site(tmp_path / 'site')
    out = tmp_path / 'cmp'
    proc = _hydrosync(site, 'compare', str(S0), '--controllers', 'pid,ftsmc', '--duration', '1', '--out', str(out),
                      '--report', str(tmp_path / 'report.md'), '--quiet', '--jobs', '1')
    assert proc.returncode == 0, proc.stderr
    rows = {r['controller']: r for r in csv.DictReader(open(out / 'results.csv', newline=''))}
    fields = list(rows['pid'])
    assert fields.index('mean_abs_error') == fields.index('settled_share') + 1  # after the built-in metrics
    for controller, row in rows.items():
        scored = _hydrosync(site, 'score', str(out / row['bag']), '--json', str(tmp_path / f'{controller}.json'))
        assert scored.returncode == 0, scored.stderr
        mean = json.loads((tmp_path / f'{controller}.json').read_text())['runs'][0]['mean']['mean_abs_error']
        assert float(row['mean_abs_error']) == pytest.approx(mean, rel=1e-12)
    report = (tmp_path / 'report.md').read_text(encoding='utf-8')
    assert '| settled | MAE | wall [s] |' in report and '- **MAE**: mean of |e| over the run, mean over followers.' in report
    proc = _hydrosync(site, 'score', *(str(out / r['bag']) for r in rows.values()))
    assert proc.returncode == 0, proc.stderr
    table = proc.stdout[proc.stdout.index('cross-bag table'):].splitlines()
    assert table[1].split()[-1] == 'mean_abs_error'
    best = min(rows, key=lambda c: float(rows[c]['mean_abs_error']))
    ranks = {line.split()[1]: table[i + 2].split()[-1] for i, line in enumerate(table) if line.startswith('S0 ')
             and line.split()[2] == '0'}
    assert ranks[best] == '#1' and sorted(ranks.values()) == ['#1', '#2']


def test_a_metric_with_the_study_view_is_summarized_by_a_study(tmp_path, mae_site):
    site = mae_site(tmp_path / 'site', views=", views=('run', 'comparison', 'study')")
    config = tmp_path / 'study.yaml'
    config.write_text(f'study:\n  name: t\n  scenario: {S0}\n  duration: 0.6\n  samples: 2\n  controllers: [pid]\n'
                      '  factors: {initial_offset: [-0.1, 0.1]}\n', encoding='utf-8')
    proc = _hydrosync(site, 'study', str(config), '--out', str(tmp_path / 'out'), '--no-bags')
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows = list(csv.DictReader(open(tmp_path / 'out' / 'results.csv', newline='')))
    summary = {s['metric']: s for s in csv.DictReader(open(tmp_path / 'out' / 'summary.csv', newline=''))}
    assert list(summary) == ['rmse', 'rmse_recovery', 'st2', 'energy_u2', 'peak_error', 'rmse_worst', 'mean_abs_error']
    values = [float(r['mean_abs_error']) for r in rows]
    assert len(values) == 2 and float(summary['mean_abs_error']['mean']) == pytest.approx(np.mean(values), rel=1e-12)


def test_a_metric_named_like_a_builtin_is_one_line_naming_both_packages(run, tmp_path, mae_site):
    site = mae_site(tmp_path / 'site', name='rmse')
    line = _one_error_line(_hydrosync(site, 'score', str(run[1])))
    assert line == ("hydrosync: error: metric name 'rmse' of package mae-metric clashes with the one of package "
                    'hydro_sync_nodes; uninstall or rename one of them')


def test_a_metric_whose_function_fails_stops_compare_naming_it_and_the_run(tmp_path, mae_site):
    site = mae_site(tmp_path / 'site', function='lambda s: 1 / 0')
    line = _one_error_line(_hydrosync(site, 'compare', str(S0), '--controllers', 'pid', '--duration', '0.3',
                                      '--out', str(tmp_path / 'cmp'), '--quiet', '--jobs', '1'))
    assert line == ("hydrosync: error: metric 'mean_abs_error' (package mae-metric) on follower 1 of the run "
                    'S0/pid seed 0 failed: ZeroDivisionError: division by zero')


@pytest.mark.parametrize('fields, needle', [
    ({'views': ('run', 'paper')}, "metric 'm': unknown view 'paper'"),
    ({'direction': 'smaller'}, "metric 'm': direction must be 'lower', 'higher' or None"),
    ({'format': 'x'}, "metric 'm': format 'x' is not a format spec of a number"),
    ({'compute': len}, "metric 'm': a computed metric needs a definition"),
    ({'compute': len, 'definition': 'd', 'views': ('details',)}, "metric 'm': a computed metric can appear in"),
])
def test_a_table_entry_that_is_not_valid_says_what_is_wrong(fields, needle):
    with pytest.raises(ConfigError, match=needle):
        Metric('m', **fields)
