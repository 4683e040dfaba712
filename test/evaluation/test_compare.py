"""Controller comparison: bags and results tables, seed statistics, skips, stable output (tuning: test_optuna_tuning.py)."""
from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.evaluation.campaigns.compare import (
    CSV_FIELDS,
    batches,
    load_comparison,
    plan_runs,
    read_results,
    run_comparison,
)

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / 'config' / 'scenarios'
S0 = SCENARIOS / 's0_step_disturbances.yaml'
S3 = SCENARIOS / 's3_nonideal.yaml'


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding='utf-8') as fh:
        return list(csv.DictReader(fh))


def test_two_controllers_on_one_scenario_write_bags_and_csv_md_json(tmp_path):
    config = load_comparison([S0], controllers='pid,smc', duration=1.0)
    result = run_comparison(config, tmp_path)
    rows = _csv_rows(tmp_path / 'results.csv')
    assert [(r['scenario'], r['controller'], r['seed'], r['stat']) for r in rows] == [
        ('S0', 'pid', '0', 'run'), ('S0', 'smc', '0', 'run')]
    assert list(rows[0]) == list(CSV_FIELDS)
    for r in rows:
        bag = tmp_path / r['bag']
        assert bag == tmp_path / 'bags' / f'S0__{r["controller"]}__seed0'
        assert (bag / 'metadata.yaml').is_file()
        assert float(r['rmse']) > 0 and float(r['energy_u2']) > 0
        per_follower = [float(v) for v in r['energy_per_follower'].split(';')]
        assert len(per_follower) == 3  # every follower; the metric columns hold their mean
        assert math.isclose(float(r['energy_u2']), sum(per_follower) / 3, rel_tol=1e-12)
        assert math.isclose(float(r['energy_l2']), sum(math.sqrt(v) for v in per_follower) / 3, rel_tol=1e-12)
        assert float(r['rmse_worst']) == max(float(v) for v in r['rmse_per_follower'].split(';'))
        assert r['events'] == ''  # not an event-triggered law
    md = (tmp_path / 'results.md').read_text()
    assert '| pid |' in md and '| smc |' in md and 'E = ∫u²dt' in md and '√E' in md
    payload = json.loads((tmp_path / 'results.json').read_text())
    assert [r['controller'] for r in payload['rows']] == ['pid', 'smc']
    assert payload['info']['n_runs'] == 2 and payload['info']['wall_time_s'] > 0
    assert len(result.runs()) == 2


def test_row_equals_the_score_of_its_bag(tmp_path):
    from hydro_sync_nodes.evaluation.scoring.bagtrace import trace_from_bag
    from hydro_sync_nodes.evaluation.scoring.score import ScoreSettings, score_trace

    config = load_comparison([S0], controllers='etasmc', duration=1.0)
    row = run_comparison(config, tmp_path).runs()[0]
    score = score_trace(trace_from_bag(tmp_path / row['bag']), ScoreSettings())
    assert row['rmse'] == pytest.approx(score.mean['rmse'], rel=1e-12)  # the mean over the followers
    assert row['energy_u2'] == pytest.approx(score.mean['energy_u2'], rel=1e-12)
    assert row['rmse_per_follower'] == pytest.approx([s.rmse for s in score.followers.values()], rel=1e-12)
    assert row['events'] >= 1  # ETASMC: its cumulative event counter at the end


def test_noisy_scenario_gives_one_row_per_seed_then_mean_std_and_bootstrap_interval(tmp_path):
    config = load_comparison([S3], controllers='pid', seeds=3, duration=1.0)
    result = run_comparison(config, tmp_path)
    rows = _csv_rows(tmp_path / 'results.csv')
    assert [(r['seed'], r['stat']) for r in rows] == [('1', 'run'), ('2', 'run'), ('3', 'run'),
                                                      ('1-3', 'mean'), ('1-3', 'std'), ('1-3', 'ci_low'),
                                                      ('1-3', 'ci_high')]
    rmse = np.array([r['rmse'] for r in result.rows[:3]])
    assert len(set(rmse)) == 3  # the seeds change the noise
    assert result.rows[3]['rmse'] == pytest.approx(rmse.mean(), rel=1e-12)
    assert result.rows[4]['rmse'] == pytest.approx(rmse.std(ddof=1), rel=1e-12)
    assert float(rows[4]['rmse']) == result.rows[4]['rmse']  # floats as repr: the exact value
    assert rows[3]['n'] == '3' and rows[3]['bag'] == ''
    assert sorted(p.name for p in (tmp_path / 'bags').iterdir()) == [f'S3__pid__seed{k}' for k in (1, 2, 3)]
    assert ' ± ' in (tmp_path / 'results.md').read_text()
    lo, hi = result.rows[5]['rmse'], result.rows[6]['rmse']
    assert rmse.min() <= lo <= rmse.mean() <= hi <= rmse.max()  # a percentile bootstrap of the mean
    summary = result.summary()
    assert len(summary) == 1 and summary[0]['stat'] == 'mean' and summary[0].ci('rmse') == (lo, hi)


def test_deterministic_scenario_runs_once_whatever_the_seed_count(tmp_path):
    config = load_comparison([S0], controllers='pid', seeds=4, duration=0.5)
    assert config.scenarios[0].seeds == (0,) and not config.scenarios[0].noisy


def test_controller_of_another_stage_is_skipped_with_a_note(tmp_path):
    config = load_comparison([S0], controllers='pid,arc', duration=0.5)
    result = run_comparison(config, tmp_path)
    assert [r['controller'] for r in result.runs()] == ['pid']
    assert len(result.skipped) == 1 and result.skipped[0]['controller'] == 'arc'
    assert 'position' in result.skipped[0]['reason']
    assert 'Skipped: `arc`' in (tmp_path / 'results.md').read_text()
    assert json.loads((tmp_path / 'results.json').read_text())['skipped'][0]['controller'] == 'arc'
    assert not any(p.name.startswith('S0__arc') for p in (tmp_path / 'bags').iterdir())


def test_results_are_identical_across_reruns_except_wall_time(tmp_path):
    config = load_comparison([S3], controllers='asmc', seeds=2, duration=0.5)
    run_comparison(config, tmp_path / 'a')
    run_comparison(config, tmp_path / 'b')
    a, b = _csv_rows(tmp_path / 'a' / 'results.csv'), _csv_rows(tmp_path / 'b' / 'results.csv')
    strip = [{k: v for k, v in r.items() if k != 'wall_s'} for r in a]
    assert strip == [{k: v for k, v in r.items() if k != 'wall_s'} for r in b]


def test_parallel_jobs_give_the_rows_of_one_job(tmp_path):
    config = load_comparison([S0], controllers='pid,dobc,smc,asmc', duration=0.3)
    one = run_comparison(config, tmp_path / 'one').runs()
    two = run_comparison(config, tmp_path / 'two', jobs=2).runs()
    assert [(r['controller'], r['rmse'], r['energy_u2']) for r in one] == \
        [(r['controller'], r['rmse'], r['energy_u2']) for r in two]


def test_batched_runs_give_the_rows_and_bags_of_runs_alone(tmp_path):
    """S0, S1 and S3 (two seeds) for two controllers: one batch per controller."""
    config = load_comparison([S0, SCENARIOS / 's1_continuous_disturbance.yaml', S3], controllers='ftsmc,etasmc',
                             seeds=2, duration=0.5)
    tasks, _ = plan_runs(config)
    assert [len(item) for item in batches(tasks)] == [4, 4]
    for jobs in (1, 2):
        run_comparison(config, tmp_path / f'alone{jobs}', batch=False, jobs=jobs)
        run_comparison(config, tmp_path / f'batched{jobs}', jobs=jobs)
        alone, batched = (_csv_rows(tmp_path / f'{kind}{jobs}' / 'results.csv') for kind in ('alone', 'batched'))
        assert len(alone) == 16  # 2 x (S0, S1, two S3 runs, their mean, std and interval bounds)
        assert [{k: v for k, v in r.items() if k != 'wall_s'} for r in alone] == \
            [{k: v for k, v in r.items() if k != 'wall_s'} for r in batched]
    for bag in (tmp_path / 'alone1' / 'bags').iterdir():
        files = sorted(p.relative_to(bag) for p in bag.rglob('*') if p.is_file())
        assert files == sorted(p.relative_to(tmp_path / 'batched1' / 'bags' / bag.name)
                               for p in (tmp_path / 'batched1' / 'bags' / bag.name).rglob('*') if p.is_file())
        for f in files:
            assert (bag / f).read_bytes() == (tmp_path / 'batched1' / 'bags' / bag.name / f).read_bytes(), f


def test_batches_keep_plan_order_and_split_large_groups_evenly():
    config = load_comparison([S3], controllers='pid', seeds=30, duration=0.2)
    tasks, _ = plan_runs(config)
    items = batches(tasks, max_runs=24)
    assert [len(i) for i in items] == [15, 15]
    assert [t.index for i in items for t in i] == list(range(30))


def test_existing_results_are_kept_unless_overwrite(tmp_path):
    config = load_comparison([S0], controllers='pid', duration=0.2)
    run_comparison(config, tmp_path)
    with pytest.raises(ConfigError, match='already holds'):
        run_comparison(config, tmp_path)
    run_comparison(config, tmp_path, overwrite=True)


def test_results_json_reads_back(tmp_path):
    config = load_comparison([S0], controllers='pid', duration=0.2)
    written = run_comparison(config, tmp_path)
    again = read_results(tmp_path)
    assert [r['controller'] for r in again.rows] == [r['controller'] for r in written.rows]
    assert again.rows[0]['rmse'] == pytest.approx(written.rows[0]['rmse'], rel=1e-5)
    assert math.isnan(again.rows[0]['st2'])  # null in JSON comes back as NaN


def _comparison_file(tmp_path: Path, gain_dir: str | None = None, extra: str = '') -> Path:
    sets = '    - name: spec\n'
    if gain_dir:
        sets += f'    - name: tuned\n      dir: {gain_dir}\n      scenarios: [S0-L]\n'
    path = tmp_path / 'cmp.yaml'
    path.write_text(
        'comparison:\n'
        '  name: tiny\n'
        '  controllers: [pid, smc]\n'
        '  scenarios:\n'
        f'    - file: {S0}\n'
        '      name: S0-L\n'
        '      override:\n'
        '        duration: 0.5\n'
        '        disturbance: {levels: [0.0, 1.6, -1.6, 2.0, -2.0, 1.0]}\n'
        '  gain_sets:\n' + sets + extra, encoding='utf-8')
    return path


def test_comparison_file_overrides_a_scenario_and_adds_a_gain_set(tmp_path):
    gains = tmp_path / 'gains'
    gains.mkdir()
    (gains / 'pid.yaml').write_text('controller: pid\nparams: {Kp: 20.0}\n', encoding='utf-8')
    config = load_comparison([_comparison_file(tmp_path, 'gains')])
    entry = config.scenarios[0]
    assert entry.name == 'S0-L' and entry.data['disturbance']['levels'][1] == 1.6 and entry.data['duration'] == 0.5
    result = run_comparison(config, tmp_path / 'out')
    keys = [(r['gains'], r['controller']) for r in result.runs()]
    assert keys == [('spec', 'pid'), ('spec', 'smc'), ('tuned', 'pid')]
    assert result.skipped == [{'gains': 'tuned', 'scenario': 'S0-L', 'controller': 'smc',
                               'reason': f'no gain file smc.yaml in {config.gain_sets[1].source}'}]
    assert (tmp_path / 'out' / 'bags' / 'S0-L__pid__seed0__tuned').is_dir()
    spec_pid, tuned_pid = result.runs()[0], result.runs()[2]
    assert spec_pid['rmse'] != tuned_pid['rmse']


def test_bad_gain_file_fails_at_load(tmp_path):
    gains = tmp_path / 'gains'
    gains.mkdir()
    (gains / 'pid.yaml').write_text('controller: pid\nparams: {Kq: 20.0}\n', encoding='utf-8')
    with pytest.raises(ConfigError, match="unknown parameter 'Kq'"):
        load_comparison([_comparison_file(tmp_path, 'gains')])


@pytest.mark.parametrize('extra, message', [
    ('  contollers: [pid]\n', "comparison: unknown key 'contollers' (did you mean 'controllers'?)"),
    ('  draws: {count: 2, sed: 1}\n', "comparison.draws: unknown key 'sed' (did you mean 'seed'?)"),
    ('  colour: red\n', "comparison: unknown key 'colour'"),
])
def test_an_unknown_comparison_key_names_the_nearest_valid_one(tmp_path, extra, message):
    path = _comparison_file(tmp_path, extra=extra)
    with pytest.raises(ConfigError) as info:
        load_comparison([path])
    assert str(info.value) == f'{path}: {message}'


def test_a_misspelt_comparison_section_is_named(tmp_path):
    path = _comparison_file(tmp_path)
    path.write_text(path.read_text().replace('comparison:', 'comparisn:', 1))
    with pytest.raises(ConfigError) as info:
        load_comparison([path])
    assert str(info.value) == f"{path}: unknown key 'comparisn' (did you mean 'comparison'?)"


@pytest.mark.parametrize('kwargs, match', [
    ({'controllers': 'pid,nope'}, "unknown controller 'nope'"),
    ({'controllers': 'pdi'}, re.escape("unknown controller 'pdi' (did you mean 'pid'?); expected one of")),
    ({'seeds': 0}, 'seeds'),
    ({'duration': -1.0}, 'duration'),
])
def test_bad_arguments_raise_one_line_config_errors(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        load_comparison([S0], **kwargs)


def test_missing_config_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match='file not found'):
        load_comparison([tmp_path / 'nope.yaml'])


def test_shipped_comparison_config_plans_every_run():
    from hydro_sync_nodes.evaluation.campaigns.compare import plan_runs

    config = load_comparison([REPO / 'config' / 'comparison.yaml'])
    names = [s.name for s in config.scenarios]
    assert names == ['S0', 'S0-L', 'S1', 'S2-P1', 'S2-P2', 'S2-P3', 'S3', 'S0-C5', 'A0', 'B0']
    tasks, skipped = plan_runs(config, bags=False)
    s3 = [t for t in tasks if t.scenario == 'S3' and t.gains == 'spec' and t.controller == 'ftsmc']
    assert len(s3) >= 10  # noise-driven: at least 10 seeds
    assert [t.controller for t in tasks if t.scenario == 'B0'] == ['arc']
    assert {(s['scenario'], s['controller']) for s in skipped if s['gains'] == 'spec'} >= {('S0', 'arc'),
                                                                                         ('B0', 'pid')}


def test_a_run_ending_in_non_finite_samples_scores_as_nan():
    from hydro_sync_nodes.engine.scenario import scenario_from_dict
    from hydro_sync_nodes.engine.simulate import simulate
    from hydro_sync_nodes.evaluation.campaigns.compare import score_run

    entry = load_comparison([S0], controllers='pid', duration=0.05).scenarios[0]
    data = {**entry.data, 'controller': {'name': 'pid'}}
    scenario = scenario_from_dict(data)
    log = simulate(scenario)
    log.followers[0].true_position[-1] = np.nan  # as a diverged run's last sample
    values = score_run(log, scenario)
    assert all(math.isnan(v) for v in values.values() if isinstance(v, float))
    assert all(v == [] for v in values.values() if isinstance(v, list))


def test_link_drop_sweep_config_plans_its_runs():
    from hydro_sync_nodes.evaluation.campaigns.compare import plan_runs

    config = load_comparison([REPO / 'config' / 'link_drop_sweep.yaml'])
    tasks, skipped = plan_runs(config, bags=False)
    assert [t.scenario for t in tasks[::2]] == [f'S0-chain-drop{d}' for d in (0, 10, 20, 30)]
    assert {t.controller for t in tasks} == {'ftsmc', 'nominal'} and not skipped
    from hydro_sync_nodes.engine.scenario import scenario_from_dict

    for t, drop in zip(tasks[::2], (0.0, 0.1, 0.2, 0.3)):
        sc = scenario_from_dict(t.data)
        assert {f.drop for f in sc.links} == ({drop} if drop else set())
        assert len(sc.links) == (4 if drop else 0)  # the chain's four directed edges


def test_draws_vary_what_the_paper_lost_the_same_way_for_every_controller(tmp_path):
    import yaml

    cfg = tmp_path / 'cmp.yaml'
    cfg.write_text(yaml.safe_dump({'comparison': {
        'name': 'draws', 'controllers': ['ftsmc', 'pid'], 'seeds': 1,
        'draws': {'count': 4, 'seed': 7, 'initial_positions': [-0.3, 0.3], 'disturbance_scale': [0.5, 1.5]},
        'scenarios': [{'file': str(S0)}, {'file': str(S0), 'name': 'S0-asis', 'draws': False}]}}))
    config = load_comparison([cfg], duration=3.5)
    tasks, _ = plan_runs(config)
    drawn = [t for t in tasks if t.scenario == 'S0']
    assert [t.seed for t in drawn] == [0, 1, 2, 3] * 2
    by_draw = {}
    for t in drawn:
        key = (t.data['plant']['initial_positions'], t.data['disturbance']['levels'])
        by_draw.setdefault(t.seed, set()).add(repr(key))
    assert all(len(v) == 1 for v in by_draw.values())  # the same draw for both controllers
    assert len({next(iter(v)) for v in by_draw.values()}) == 4  # and four different draws
    for t in drawn:
        assert all(-0.3 <= x <= 0.3 for row in t.data['plant']['initial_positions'] for x in row)
        factor = t.data['disturbance']['levels'][1] / 0.8
        assert 0.5 <= factor <= 1.5 and t.data['seed'] == t.seed
    assert [t.bag is not None for t in drawn] == [True, False, False, False] * 2  # the first draw's bag only
    assert [t.seed for t in tasks if t.scenario == 'S0-asis'] == [0, 0]
    result = run_comparison(config, tmp_path / 'out')
    summary = {(r.scenario, r.controller): r for r in result.summary()}
    row = summary[('S0', 'ftsmc')]
    assert row.n == 4 and row.ci('rmse')[0] <= row['rmse'] <= row.ci('rmse')[1]
    assert summary[('S0-asis', 'pid')].stat == 'run'
