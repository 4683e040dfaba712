"""Studies: Monte Carlo and factorial designs from YAML, one results table, bootstrap summary, figures, either executor."""
from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.evaluation.campaigns.executors import DaskExecutor
from hydro_sync_nodes.evaluation.campaigns.study import load_study, plan_study, run_study
from hydro_sync_nodes.evaluation.tables.summary import bootstrap_ci

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / 'config' / 'studies' / 'example.yaml'


def _study(tmp_path: Path, body: str, name: str = 'study.yaml') -> Path:
    path = tmp_path / name
    path.write_text('study:\n  name: t\n  scenario: ' + str(REPO / 'config' / 'scenarios' / 's0_step_disturbances.yaml')
                    + '\n  duration: 0.6\n' + body, encoding='utf-8')
    return path


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open(encoding='utf-8') as fh:
        return list(csv.DictReader(fh))


def test_example_study_plans_every_point_with_every_arm_on_the_same_draws():
    config = load_study(EXAMPLE)
    tasks, meta = plan_study(config, bags=False)
    assert len(config.points) == 4 and list(config.topologies) == ['all_to_all_3', 'chain3-first']
    assert len(tasks) == 4 * 2 * 2
    by_point = {}
    for t, m in zip(tasks, meta):
        key = (m['point'], m['initial_offset'], m['disturbance_scale'], m['mass'])
        by_point.setdefault(m['point'], set()).add(key)
        base = config.base['plant']['initial_positions']
        assert t.data['plant']['initial_positions'][0][0] == pytest.approx(base[0][0] + m['initial_offset'])
        assert t.data['perturbation']['mass'] == pytest.approx(m['mass'])
        assert t.seed == m['point']  # monte carlo: point k has noise seed k
    assert all(len(v) == 1 for v in by_point.values())  # one draw per point, shared by every arm
    assert len({next(iter(v)) for v in by_point.values()}) == 4
    ranges = config.factors
    assert all(ranges['mass'][0] <= p.factors['mass'] <= ranges['mass'][1] for p in config.points)
    assert load_study(EXAMPLE, samples=7).points[:4] == config.points  # point k does not depend on the count


def test_factorial_design_runs_the_product_of_the_levels(tmp_path):
    config = load_study(_study(tmp_path, '  design: factorial\n  controllers: [pid]\n'
                                         '  factors: {disturbance_scale: [0.5, 1.5], seed: [0, 1, 2]}\n'))
    assert [(p.factors['disturbance_scale'], p.seed) for p in config.points] == [
        (a, b) for a in (0.5, 1.5) for b in (0, 1, 2)]



def test_a_topology_mapping_may_name_itself(tmp_path):
    config = load_study(_study(tmp_path, '  controllers: [pid]\n  samples: 1\n  topologies:\n'
                                         '    - {name: ring3, preset: ring, n: 3, pinned: first}\n'
                                         '    - {preset: chain, n: 3, pinned: first}\n'))
    assert list(config.topologies) == ['ring3', 'chain3-first']
def test_study_writes_results_summary_with_bootstrap_intervals_and_figures(tmp_path):
    path = _study(tmp_path, '  samples: 3\n  controllers: [pid, smc]\n'
                            '  factors: {initial_offset: [-0.1, 0.1], damping: [0.5, 1.5]}\n')
    result = run_study(load_study(path), tmp_path / 'out')
    out = tmp_path / 'out'
    rows = _csv(out / 'results.csv')
    assert len(rows) == 6 and {r['status'] for r in rows} == {'completed'}
    assert len(list((out / 'bags').iterdir())) == 6
    summary = {(s['controller'], s['metric']): s for s in _csv(out / 'summary.csv')}
    pid = [float(r['rmse']) for r in rows if r['controller'] == 'pid']
    lo, hi = bootstrap_ci(pid)
    s = summary[('pid', 'rmse')]
    assert float(s['ci_low']) == pytest.approx(lo) and float(s['ci_high']) == pytest.approx(hi)
    assert float(s['mean']) == pytest.approx(sum(pid) / 3) and s['finite'] == '3'
    assert (out / 'arms.png').is_file() and (out / 'factors.png').is_file() and (out / 'study.json').is_file()
    assert result['n_runs'] == 6
    with pytest.raises(ConfigError, match='already holds results.csv'):
        run_study(load_study(path), out)


def test_dask_and_no_batch_give_the_rows_of_the_batched_process_pool(tmp_path):
    config = load_study(_study(tmp_path, '  samples: 2\n  controllers: [pid, smc]\n  factors: {mass: [0.8, 1.2]}\n'))
    run_study(config, tmp_path / 'pool', bags=False, jobs=2)
    run_study(config, tmp_path / 'alone', bags=False, batch=False)
    with DaskExecutor(n_workers=2) as dask:
        run_study(config, tmp_path / 'dask', bags=False, executor=dask)
    strip = lambda out: [{k: v for k, v in r.items() if k != 'wall_s'} for r in _csv(out / 'results.csv')]  # noqa: E731
    assert strip(tmp_path / 'dask') == strip(tmp_path / 'pool') == strip(tmp_path / 'alone')
    assert not (tmp_path / 'dask' / 'bags').exists()


@pytest.mark.parametrize('body, match', [
    ('  samples: 2\n  factors: {height: [0, 1]}\n', "study.factors: unknown key 'height'; expected one of initial_offset,"),
    ('  samples: 2\n  factors: {dampng: [0, 1]}\n',
     re.escape("study.factors: unknown key 'dampng' (did you mean 'damping'?); expected one of")),
    ('  samples: 2\n  factors: {seed: [0, 1]}\n', 'factors.seed: a monte_carlo design gives point k'),
    ('  samples: 2\n  factors: {mass: [1.2]}\n', 'factors.mass: a monte_carlo factor is a range'),
    ('  design: factorial\n  factors: {mass: 1.2}\n', 'factors.mass: a factorial factor is a non-empty list'),
    ('  design: factorial\n  factors: {mass: [0.0, 1.0]}\n', 'factors.mass: must be > 0'),
    ('  samples: 0\n', 'samples: a monte_carlo design needs an integer >= 1'),
    ('  samples: 2\n  topologies: [{preset: chain, n: 4}]\n', '4 followers, the base scenario has 3'),
    ('  samples: 2\n  controllers: [arc]\n', "'arc' does not apply"),
    ('  samples: 2\n  colour: red\n', "study: unknown key 'colour'; expected one of controllers,"),
    ('  samples: 2\n  topologys: []\n', re.escape("study: unknown key 'topologys' (did you mean 'topologies'?)")),
])
def test_bad_study_files_are_one_line_config_errors(tmp_path, body, match):
    with pytest.raises(ConfigError, match=match) as info:
        load_study(_study(tmp_path, body))
    assert '\n' not in str(info.value)
