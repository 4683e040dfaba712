"""Equal-budget gain tuning (``hydrosync tune``): the comparison config's ``tuning`` section.

The same Latin-hypercube design of multiplicative factors around the spec defaults for every
controller, objective RMSE on one scenario with a fixed seed, subject to one energy cap
(:class:`~.config.TuningSpec`).
"""
from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..core.controllers import CONTROLLERS, make_params
from ..core.errors import ConfigError
from ..engine.yamlio import dump_yaml
from .cells import csv_table, is_finite
from .config import ComparisonConfig, TuningSpec
from .formats import json_value
from .rows import Row
from .runs import ProgressFn, make_task, run_tasks

__all__ = ['TUNING_GAINS', 'latin_hypercube', 'tune_gains', 'tuning_candidates']

#: Gain-set label of the tuning runs.
TUNING_GAINS = 'tuning'


def latin_hypercube(n: int, dims: int, seed: int) -> np.ndarray:
    """(n, dims) points in [0, 1): one point per stratum of every dimension, strata shuffled."""
    rng = np.random.default_rng(seed)
    u = np.empty((n, dims))
    for d in range(dims):
        u[:, d] = (rng.permutation(n) + rng.random(n)) / n
    return u


def _round_sig(x: float, digits: int) -> float:
    return float(f'{x:.{digits}g}')


def tuning_candidates(spec: TuningSpec, controller: str) -> list[dict[str, float]]:
    """The candidate gains of ``controller``: the spec default first, then the shared design.

    Every controller gets the same unit-cube design (its first ``len(gains)`` columns), mapped
    log-uniformly onto ``[box_low, box_high] x default`` of each tuned gain.
    """
    names = spec.gains[controller]
    defaults = make_params(controller, {})
    lo, hi = spec.box
    dims = max(len(v) for v in spec.gains.values())
    design = latin_hypercube(max(spec.budget - 1, 0), dims, spec.sample_seed) if spec.budget > 1 else np.zeros((0, dims))
    out = [{n: float(getattr(defaults, n)) for n in names}]
    for row in design:
        cand = {}
        for k, n in enumerate(names):
            factor = lo * (hi / lo) ** row[k]
            cand[n] = _round_sig(float(getattr(defaults, n)) * factor, spec.digits)
        out.append(cand)
    return out


def tune_gains(
    config: ComparisonConfig,
    *,
    controllers: Sequence[str] | None = None,
    jobs: int = 1,
    out_dir: str | Path | None = None,
    progress: ProgressFn | None = None,
    budget: int | None = None,
) -> dict[str, Any]:
    """Equal-budget tuning (see :class:`TuningSpec`); writes one gain file per controller and ``tuning.csv``.

    Selection: the feasible candidate (run completed, ``∫u²dt <= energy_cap``) with the lowest
    RMSE (ties: lower energy, then earlier candidate). If no candidate is feasible the spec
    default is kept and the file says so.

    Returns:
        ``{'out': dir, 'wall_time_s': s, 'controllers': {name: {'params', 'rmse', 'energy_u2', 'note'}}}``.

    Raises:
        ConfigError: the config has no ``tuning`` section, or a controller has no tuned gains listed.
    """
    spec = config.tuning
    if spec is None:
        raise ConfigError(f'{config.source}: no tuning section; add comparison.tuning to tune gains')
    if budget is not None:
        if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
            raise ConfigError(f'--budget must be an integer >= 1, got {budget!r}')
        spec = dataclasses.replace(spec, budget=budget)
    chosen = tuple(controllers) if controllers else tuple(c for c in config.controllers if c in spec.gains)
    entry = config.scenario(spec.scenario)
    for c in chosen:
        if c not in spec.gains:
            raise ConfigError(f'{config.source}: tuning.gains lists no gains for controller {c!r}')
        if entry.stage not in CONTROLLERS[c].stages:
            raise ConfigError(f'controller {c!r} does not apply to the tuning scenario {entry.name} ({entry.stage})')
    out = Path(out_dir) if out_dir is not None else spec.out
    tasks, owners = [], []
    for c in chosen:
        for k, cand in enumerate(tuning_candidates(spec, c)):
            tasks.append(make_task(len(tasks), entry, c, cand, spec.seed, TUNING_GAINS, None, TUNING_GAINS))
            owners.append((c, k, cand))
    if progress is not None:
        progress(f'tuning {len(chosen)} controllers x {spec.budget} candidates on {entry.name} (seed {spec.seed})')
    start = time.perf_counter()
    rows = run_tasks(tasks, None, jobs, progress)
    wall = time.perf_counter() - start
    out.mkdir(parents=True, exist_ok=True)
    table: list[Row] = []
    result: dict[str, Any] = {'out': str(out), 'wall_time_s': wall, 'controllers': {}}
    for c in chosen:
        cands = [(k, cand, r) for (cc, k, cand), r in zip(owners, rows) if cc == c]
        feasible = [(k, cand, r) for k, cand, r in cands
                    if r.status == 'completed' and is_finite(r['rmse']) and is_finite(r['energy_u2'])
                    and r['energy_u2'] <= spec.energy_cap]
        if feasible:
            k, cand, r = min(feasible, key=lambda x: (x[2]['rmse'], x[2]['energy_u2'], x[0]))
            note = f'candidate {k} of {len(cands)} (0 = spec default): lowest RMSE among {len(feasible)} feasible'
        else:
            k, cand, r = cands[0]
            note = f'no candidate met the energy cap {spec.energy_cap:g}; the spec default is kept'
        for kk, cc, rr in cands:
            table.append(Row('', entry.name, c, spec.seed, rr.status, values={
                'candidate': kk, **cc, 'rmse': rr['rmse'], 'energy_u2': rr['energy_u2'],
                'feasible': any(kk == f[0] for f in feasible), 'chosen': kk == k, 'wall_s': rr['wall_s']}))
        doc = {
            'controller': c,
            'gain_set': out.name,
            'params': {n: cand[n] for n in spec.gains[c]},
            'tuning': {
                'procedure': 'equal-budget Latin-hypercube search around the spec defaults',
                'objective': f'RMSE of follower 1 on {entry.name} (seed {spec.seed})',
                'constraint': f'run completed and energy E = integral of u^2 dt <= {spec.energy_cap:g}',
                'budget': spec.budget,
                'box': f'[{spec.box[0]:g}, {spec.box[1]:g}] x spec default, log-uniform',
                'sample_seed': spec.sample_seed,
                'spec_default': {n: float(getattr(make_params(c, {}), n)) for n in spec.gains[c]},
                'chosen': note,
                'rmse': json_value(float(r['rmse'])),
                'energy_u2': json_value(float(r['energy_u2'])),
                'spec_default_rmse': json_value(float(cands[0][2]['rmse'])),
                'spec_default_energy_u2': json_value(float(cands[0][2]['energy_u2'])),
            },
        }
        header = (f'# Gains of {c!r} from `hydrosync tune` (generated; rerun the command instead of editing).\n')
        (out / f'{c}.yaml').write_text(header + dump_yaml(doc), encoding='utf-8')
        result['controllers'][c] = {'params': doc['params'], 'rmse': r['rmse'], 'energy_u2': r['energy_u2'],
                                    'note': note}
    names = sorted({n for row in table for n in row.values} - {'candidate', 'rmse', 'energy_u2', 'feasible',
                                                                'chosen', 'wall_s'})
    fields = ['controller', 'candidate', *names, 'rmse', 'energy_u2', 'status', 'feasible', 'chosen', 'wall_s']
    (out / 'tuning.csv').write_text(csv_table(fields, table), encoding='utf-8')
    return result
