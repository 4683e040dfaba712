"""Tuning on Optuna: studies in SQLite, the same sampler for every controller, held-out draws, Pareto fronts, resume."""
from __future__ import annotations

import csv
import math
import sqlite3
from pathlib import Path

import optuna
import pytest

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.evaluation.campaigns.compare import load_comparison, read_gain_file
from hydro_sync_nodes.evaluation.tables.rows import Row
from hydro_sync_nodes.evaluation.campaigns.tuning import tune_gains, trial_values, training_entry

REPO = Path(__file__).resolve().parents[2]
S0 = REPO / 'config' / 'scenarios' / 's0_step_disturbances.yaml'


def _config(tmp_path: Path, tuning: str, draws: str = '  draws: {count: 3, seed: 0}\n') -> Path:
    path = tmp_path / 'cmp.yaml'
    path.write_text(
        'comparison:\n  name: tiny\n  controllers: [pid, smc]\n' + draws +
        f'  scenarios:\n    - file: {S0}\n      override: {{duration: 1.5, metrics: {{t_d: 1.0}}}}\n'
        '  tuning:\n    scenario: S0\n    out: tuned\n    gains: {pid: [Kp, Kd], smc: [K, lam]}\n' + tuning,
        encoding='utf-8')
    return path


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open(encoding='utf-8') as fh:
        return list(csv.DictReader(fh))


def test_pareto_tuning_writes_a_sqlite_study_per_controller_gain_files_and_the_front(tmp_path):
    config = load_comparison([_config(tmp_path, '    budget: 5\n    train_draws: 2\n    batch_trials: 3\n'
                                               '    energy_cap: 1000\n')])
    result = tune_gains(config)
    out = tmp_path / 'tuned'
    with sqlite3.connect(out / 'tuning.db') as db:  # a real SQLite database, one study per controller
        names = sorted(r[0] for r in db.execute('select study_name from studies'))
    assert names == ['pid', 'smc']
    study = optuna.load_study(study_name='pid', storage=f'sqlite:///{out / "tuning.db"}')
    trials = study.get_trials()
    assert len(trials) == 5 and all(t.state.name == 'COMPLETE' for t in trials)
    assert trials[0].params == {'Kp': 40.0, 'Kd': 12.0} and trials[0].user_attrs['spec_default']
    table = _csv(out / 'tuning.csv')
    assert len(table) == 10 and sum(r['chosen'] == 'true' for r in table) == 2
    pid = [r for r in table if r['controller'] == 'pid']
    best = min(pid, key=lambda r: float(r['error']))
    assert best['chosen'] == 'true' and best['pareto'] == 'true'  # the lowest error is on the front
    front = [r for r in _csv(out / 'pareto.csv') if r['controller'] == 'pid']
    for r in front:  # no trial dominates a front point
        e, u = float(r['error']), float(r['energy_u2'])
        assert not any(float(x['error']) < e and float(x['energy_u2']) < u for x in pid)
    assert (out / 'pareto.png').stat().st_size > 5000
    doc = (out / 'pid.yaml').read_text(encoding='utf-8')
    assert 'train_draws' in doc and 'objective' in doc and 'held_out' in doc
    params = read_gain_file(out / 'pid.yaml', 'pid')
    assert params == result['controllers']['pid']['params'] == {k: float(best[k]) for k in ('Kp', 'Kd')}


def test_training_draws_are_disjoint_from_the_comparison_draws(tmp_path):
    config = load_comparison([_config(tmp_path, '    train_draws: 3\n    train_seed: 1000\n')])
    train = training_entry(config, config.tuning)
    assert train.seeds == (1000, 1001, 1002) and set(train.seeds).isdisjoint(config.scenarios[0].seeds)
    held = [config.scenarios[0].run_data(k)['plant']['initial_positions'] for k in config.scenarios[0].seeds]
    assert all(train.run_data(k)['plant']['initial_positions'] not in held for k in train.seeds)
    with pytest.raises(ConfigError, match='train_seed: 2 < draws.count 3'):
        load_comparison([_config(tmp_path, '    train_seed: 2\n')])


def test_the_objective_averages_over_followers_and_draws_and_a_failed_run_is_infeasible():
    rows = [Row('', 'S0', 'pid', k, 'completed', values={'rmse': r, 'rmse_recovery': rr, 'energy_u2': e,
                                                          'wall_s': 1.0})
            for k, (r, rr, e) in enumerate([(0.2, 0.1, 4.0), (0.4, math.nan, 6.0)])]
    v = trial_values(rows)
    assert v['error'] == pytest.approx((0.15 + 0.4) / 2) and v['energy_u2'] == 5.0 and v['not_completed'] == 0
    rows[1].status = 'diverged'
    bad = trial_values(rows)
    assert bad['not_completed'] == 1 and bad['error'] == math.inf and 'diverged (draw 1)' in bad['status']


def test_single_objective_with_an_energy_cap_keeps_the_spec_default_when_nothing_is_feasible(tmp_path):
    config = load_comparison([_config(tmp_path, '    budget: 3\n    train_draws: 1\n    energy_cap: 0.0\n'
                                               '    objective: single\n')])
    result = tune_gains(config, controllers=['pid'])
    assert result['controllers']['pid']['params'] == {'Kp': 40.0, 'Kd': 12.0}
    assert 'spec default (trial 0) is kept' in result['controllers']['pid']['note']
    study = optuna.load_study(study_name='pid', storage=f'sqlite:///{tmp_path / "tuned" / "tuning.db"}')
    assert all(t.constraints['energy_over_cap'] > 0 for t in study.trials)  # an Optuna constraint
    assert not (tmp_path / 'tuned' / 'pareto.csv').exists()


def test_same_sampler_and_seed_give_every_controller_the_same_factors(tmp_path):
    for sampler in ('tpe', 'random'):
        config = load_comparison([_config(tmp_path, f'    budget: 4\n    train_draws: 1\n    sampler: {sampler}\n')])
        tune_gains(config, out_dir=tmp_path / sampler)
        rows = _csv(tmp_path / sampler / 'tuning.csv')
        pid = [x for r in rows if r['controller'] == 'pid' for x in (float(r['Kp']) / 40.0, float(r['Kd']) / 12.0)]
        smc = [x for r in rows if r['controller'] == 'smc' for x in (float(r['K']) / 1.2, float(r['lam']) / 0.8)]
        assert pid == pytest.approx(smc, rel=1e-2)  # the same points in factor space (up to 3-digit rounding)
        assert pid[:2] == [1.0, 1.0] and all(0.25 * 0.99 <= f <= 4.0 * 1.01 for f in pid)  # trial 0: spec default
        study = optuna.load_study(study_name='pid', storage=f'sqlite:///{tmp_path / sampler / "tuning.db"}')
        assert study.user_attrs['procedure']['sampler'] == sampler


def test_an_existing_study_needs_resume_which_continues_it_to_the_budget(tmp_path):
    config = load_comparison([_config(tmp_path, '    budget: 2\n    train_draws: 1\n')])
    tune_gains(config, controllers=['pid'])
    with pytest.raises(ConfigError, match="already holds a study of 'pid'; pass --resume"):
        tune_gains(config, controllers=['pid'])
    tune_gains(config, controllers=['pid'], budget=4, resume=True)
    study = optuna.load_study(study_name='pid', storage=f'sqlite:///{tmp_path / "tuned" / "tuning.db"}')
    assert len(study.trials) == 4
    with pytest.raises(ConfigError, match='made with sampler'):
        tune_gains(config, controllers=['pid'], budget=5, resume=True, sampler='random')
    with pytest.raises(ConfigError, match="holds no study of 'smc'"):
        tune_gains(config, controllers=['smc'], resume=True)
    with pytest.raises(ConfigError, match='exclude each other'):
        tune_gains(config, controllers=['pid'], resume=True, overwrite=True)
    tune_gains(config, controllers=['pid'], overwrite=True)  # deleted and made again: the budget of 2 trials
    study = optuna.load_study(study_name='pid', storage=f'sqlite:///{tmp_path / "tuned" / "tuning.db"}')
    assert len(study.trials) == 2


def test_a_tuning_interrupted_in_its_first_round_resumes_to_gain_files(tmp_path):
    """The spec default (trial 0) was running when the tuning stopped: --resume runs it again."""
    from hydro_sync_nodes.evaluation.campaigns.tuning import _ask, open_studies

    config = load_comparison([_config(tmp_path, '    budget: 3\n    train_draws: 1\n')])
    spec = config.tuning
    storage = tmp_path / 'tuned' / 'tuning.db'
    storage.parent.mkdir()
    studies = open_studies(storage, spec, training_entry(config, spec), ['pid'], resume=False)
    _ask(studies['pid'], spec, 'pid')  # trial 0 left running, as by Ctrl-C in round 1
    result = tune_gains(config, controllers=['pid'], resume=True)
    study = optuna.load_study(study_name='pid', storage=f'sqlite:///{storage}')
    complete = study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))
    assert len(complete) == 3 and [t.user_attrs.get('spec_default', False) for t in complete] == [True, False, False]
    assert result['controllers']['pid']['params'] and (tmp_path / 'tuned' / 'pid.yaml').is_file()
