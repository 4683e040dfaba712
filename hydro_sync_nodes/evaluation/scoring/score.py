"""Scores of a run: the paper's metrics per follower, their mean, and synchronization between followers.

Beside the paper's metrics (:data:`PRIMARY_KEYS`) every follower gets :class:`FollowerDetails`:
actuator saturation, chattering, controller events, per-injection peaks and, for plants that
record them, chamber pressures against the supply and tank pressures. The metrics other packages
add to the metric table (:mod:`hydro_sync_nodes.core.metrics.table`) are computed for every
follower from its :class:`~hydro_sync_nodes.core.metrics.FollowerSeries`.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml

from ...core import metrics
from ...core.errors import ConfigError
from ...core.metrics.table import Metric, MetricError, computed_in, names_in
from ...core.plants import plant_class
from ...engine.yamlio import load_yaml_text
from ..tables.cells import number
from .finite_time import reaching_checks
from .leader_estimation import estimator_convergence
from .trace import FollowerTrace, RunTrace

__all__ = ['DETAIL_KEYS', 'PRIMARY_KEYS', 'FollowerDetails', 'RunScore', 'ScoreSettings', 'format_details',
           'format_table', 'realtime_record', 'scenario_config', 'score_trace']

#: The built-in metrics of a run's mean and worst follower (the metric table's ``run`` view), in order.
PRIMARY_KEYS = names_in('run', builtin=True)
#: Scalar keys of :meth:`FollowerDetails.scalars`, in order (the ``details`` view).
DETAIL_KEYS = names_in('details', builtin=True)


@dataclass(frozen=True)
class ScoreSettings:
    """Metric settings (spec 5): band ``eps``, dwell ``t_w`` [s], disturbance instant ``t_d`` [s]."""

    eps: float = metrics.DEFAULT_EPS
    t_w: float = metrics.DEFAULT_T_W
    t_d: float = metrics.DEFAULT_T_D
    st2_variant: str = 'first_entry'

    def to_dict(self) -> dict[str, Any]:
        return {'eps': self.eps, 't_w': self.t_w, 't_d': self.t_d, 'st2_variant': self.st2_variant}


@dataclass(frozen=True)
class FollowerDetails:
    """Actuator, controller and plant-internal metrics of one follower (see ``metrics.METRIC_DEFINITIONS``).

    Attributes:
        saturation_limit: the scenario's actuator saturation (None: none, or unknown).
        saturation_share: share of samples at that limit (None when it is undefined; see the note).
        saturation_note: why ``saturation_share`` is None.
        clipped_share: share of samples whose applied input differs from the command.
        chattering: total variation per second of the applied input.
        chattering_command: the same of the controller command.
        events: last value of the ``events`` diagnostic (None without one).
        peak_per_injection: peak ``|e|`` between each injection and the next.
        pressure: chamber pressures (None for plants without them; see the note).
        pressure_note: why ``pressure`` is None although the plant records chamber pressures.
    """

    saturation_limit: float | None
    saturation_share: float | None
    saturation_note: str | None
    clipped_share: float
    chattering: metrics.ChatteringIndex
    chattering_command: metrics.ChatteringIndex
    events: float | None
    peak_per_injection: tuple[metrics.PeakError, ...] = ()
    pressure: metrics.PressureStats | None = None
    pressure_note: str | None = None

    def scalars(self) -> dict[str, float | None]:
        """The :data:`DETAIL_KEYS` values (None: not applicable to this run)."""
        p = self.pressure
        return {
            'saturation_limit': self.saturation_limit,
            'saturation_share': self.saturation_share,
            'clipped_share': self.clipped_share,
            'chattering': self.chattering.overall,
            'chattering_command': self.chattering_command.overall,
            'events': self.events,
            'pressure_peak': p.peak_overall if p else None,
            'time_at_supply': p.time_at_supply_any if p else None,
            'time_at_tank': p.time_at_tank_any if p else None,
            'time_at_pressure_limit': p.time_at_limit_any if p else None,
        }

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {k: _json_float(v) for k, v in self.scalars().items()}
        out['saturation_note'] = self.saturation_note
        out['chattering_per_channel'] = [_json_float(v) for v in self.chattering.per_channel]
        out['chattering_command_per_channel'] = [_json_float(v) for v in self.chattering_command.per_channel]
        out['peak_per_injection'] = [_json_float(p.value) for p in self.peak_per_injection]
        out['peak_time_per_injection'] = [_json_float(p.time) for p in self.peak_per_injection]
        out['pressure'] = self.pressure.to_dict() if self.pressure else None
        if self.pressure_note:
            out['pressure_note'] = self.pressure_note
        return out


@dataclass
class RunScore:
    """Scores of one run.

    Attributes:
        followers: 1-based follower number -> :class:`metrics.FollowerScore`.
        mean: mean over followers of each primary metric (NaN if any follower's is NaN), and
            ``settled_at_td``: every follower settled before ``t_d``.
        worst: the worst follower's value of each primary metric (the largest, the smallest of an
            added metric whose higher values are better; NaN if any is NaN).
        sync: synchronization error between followers (None with a single follower).
        evaluated: the follower the paper's tables report (``metrics.follower`` of the config).
        details: 1-based follower number -> :class:`FollowerDetails` (empty if not computed).
        seed: the run's random seed from the bag metadata (``'?'`` if unknown).
        reaching: 1-based follower -> the finite-time reaching check (laws with a bound only).
        realtime: of a realtime run, what it kept of its periods (:func:`realtime_record`); empty
            for other runs.
        estimator: 1-based follower -> its leader estimate's convergence against the bound
            (:mod:`~hydro_sync_nodes.evaluation.scoring.leader_estimation`); empty without leader estimators.
        computed: 1-based follower -> the value of each metric added to the metric table (those
            with a ``compute`` function); empty without such metrics. Those of the ``run`` view
            are also in ``mean`` and ``worst``.
        measured: scored from the measured ``joint_states`` with the command as the input (a bag
            without ``plant_state``: a run of real arms), not from the true plant state.
    """

    source: str
    scenario: str
    controller: str
    settings: ScoreSettings
    followers: dict[int, metrics.FollowerScore]
    mean: dict[str, float]
    sync: metrics.SyncScore | None
    evaluated: int = 1
    status: str = 'completed'
    extra: dict[str, Any] = field(default_factory=dict)
    details: dict[int, FollowerDetails] = field(default_factory=dict)
    seed: str = '?'
    worst: dict[str, float] = field(default_factory=dict)
    reaching: dict[int, Any] = field(default_factory=dict)
    realtime: dict[str, Any] = field(default_factory=dict)
    estimator: dict[int, Any] = field(default_factory=dict)
    computed: dict[int, dict[str, float]] = field(default_factory=dict)
    measured: bool = False

    def sync_pairs(self) -> list[tuple[int, int, float, float]]:
        """``(i, j, max, rms)`` for every follower pair i < j (1-based), empty with one follower."""
        if self.sync is None:
            return []
        return [(p.i + 1, p.j + 1, p.max_error, p.rms_error) for p in metrics.sync_pairs(self.sync)]

    def to_dict(self) -> dict[str, Any]:
        return {
            'source': self.source,
            'scenario': self.scenario,
            'controller': self.controller,
            'status': self.status,
            'settings': self.settings.to_dict(),
            'evaluated_follower': self.evaluated,
            'followers': {str(i): {**s.to_dict(), **{k: _json_float(v) for k, v in self.computed.get(i, {}).items()},
                                   **(self.reaching[i].to_dict() if i in self.reaching else {}),
                                   **(self.estimator[i].to_dict() if i in self.estimator else {})}
                          for i, s in self.followers.items()},
            'mean': {k: (v if isinstance(v, bool) else _json_float(v)) for k, v in self.mean.items()},
            'worst': {k: _json_float(v) for k, v in self.worst.items()},
            'sync': self.sync.to_dict() if self.sync is not None else None,
            **({'extra': self.extra} if self.extra else {}),
            'seed': self.seed,
            'follower_details': {str(i): d.to_dict() for i, d in self.details.items()},
            'sync_pairs': [{'followers': [i, j], 'max_error': _json_float(mx), 'rms_error': _json_float(rms)}
                           for i, j, mx, rms in self.sync_pairs()],
            **({'realtime': self.realtime} if self.realtime else {}),
            **({'state_source': 'measured'} if self.measured else {}),
        }


def realtime_record(metadata: dict[str, Any]) -> dict[str, Any]:
    """What a realtime run kept of its periods, from its ``run_stats``: ``steps``, ``late_periods``,
    ``late_share`` (late periods over steps), ``centred`` (steps with the valve centred, per
    follower) and ``slipped_steps``. Empty for a run that is not realtime or records no counts."""
    if metadata.get('mode') != 'realtime':
        return {}
    try:
        plant = json.loads(metadata.get('run_stats') or '{}').get('plant') or {}
    except (ValueError, AttributeError):
        return {}
    steps = int(plant.get('steps') or 0)
    if not steps:
        return {}
    if metadata.get('plant') == 'external':  # the conductor's periods; what each follower did with them
        try:
            followers = json.loads(metadata.get('run_stats') or '{}').get('followers') or {}
        except (ValueError, AttributeError):
            followers = {}
        counts = [followers.get(f'follower_{i + 1}') or {} for i in range(len(followers))]
        return {'plant': 'external', 'steps': steps,
                'skipped': [int(c.get('steps_skipped') or 0) for c in counts],
                'watchdog_zero': [int(c.get('stale_state_steps') or 0) for c in counts]}
    late = int(plant.get('late_periods') or 0)
    return {'steps': steps, 'late_periods': late, 'late_share': late / steps,
            'centred': [int(n) for n in plant.get('centred') or ()],
            'slipped_steps': int(plant.get('slipped_steps') or 0)}


def _json_float(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def scenario_config(trace: RunTrace) -> dict[str, Any] | None:
    """The resolved scenario recorded in the bag (``metadata['config_yaml']``), None if absent or unreadable."""
    raw = trace.metadata.get('config_yaml')
    if not raw:
        return None
    try:
        value = load_yaml_text(raw)
    except yaml.YAMLError:
        return None
    return value if isinstance(value, dict) else None


def plant_pressures(kind: Any) -> tuple[str, ...]:
    """The internal names plant ``kind`` declares as chamber pressures (none for an unknown kind)."""
    try:
        return plant_class(kind).pressure_internals
    except ConfigError:
        return ()


def plant_units(kind: Any) -> tuple[str, str]:
    """``(position unit, input label)`` plant ``kind`` declares (``('', 'input')`` for an unknown kind)."""
    try:
        cls = plant_class(kind)
    except ConfigError:
        return '', 'input'
    return cls.position_unit, cls.input_label


def _section(cfg: dict[str, Any] | None, *path: str) -> dict[str, Any]:
    node: Any = cfg or {}
    for key in path:
        node = node.get(key) if isinstance(node, dict) else None
    return node if isinstance(node, dict) else {}


def _saturation(cfg: dict[str, Any] | None) -> tuple[float | None, str | None]:
    """The actuator saturation of the scenario, or None and why."""
    if cfg is None:
        return None, 'the bag records no scenario config (config_yaml)'
    for section in ('nonideal', 'actuator'):
        value = _section(cfg, section).get('saturation')
        if value is None:
            continue
        try:
            limit = float(value)
        except (TypeError, ValueError):
            return None, f'{section}.saturation is not a number ({value!r})'
        if math.isinf(limit):
            return None, f'the scenario has no actuator saturation ({section}.saturation = inf)'
        if not limit > 0.0:
            return None, f'{section}.saturation must be > 0, got {limit!r}'
        return limit, None
    return None, 'the scenario has no actuator saturation (no nonideal.saturation)'


def _pressures(
    f: FollowerTrace, dt: float, cfg: dict[str, Any] | None
) -> tuple[metrics.PressureStats | None, str | None]:
    cols = metrics.chamber_pressure_columns(f.internal_names, plant_pressures(_section(cfg, 'plant').get('kind'))) \
        if f.internals.size else ()
    if not cols:
        return None, None
    params = _section(cfg, 'plant', 'params')
    try:
        p_s, p_r = float(params['p_s']), float(params['p_r'])
    except (KeyError, TypeError, ValueError):
        return None, 'the plant params in config_yaml give no supply/tank pressure (p_s, p_r)'
    names = tuple(f.internal_names[c] for c in cols)
    return metrics.pressure_stats(f.internals[:, list(cols)], dt, p_s, p_r, names), None


def _details(
    trace: RunTrace, f: FollowerTrace, e: np.ndarray, injections: tuple[float, ...], cfg: dict[str, Any] | None
) -> FollowerDetails:
    limit, note = _saturation(cfg)
    share = metrics.saturation_share(f.applied_input, limit) if limit is not None else None
    pressure, pressure_note = _pressures(f, trace.dt, cfg)
    return FollowerDetails(
        saturation_limit=limit,
        saturation_share=share,
        saturation_note=note,
        clipped_share=metrics.clipped_share(f.command, f.applied_input),
        chattering=metrics.chattering_index(trace.t, f.applied_input),
        chattering_command=metrics.chattering_index(trace.t, f.command),
        events=metrics.event_count(f.diagnostic_names, f.diagnostics),
        peak_per_injection=metrics.peak_per_injection(trace.t, e, injections) if injections else (),
        pressure=pressure,
        pressure_note=pressure_note,
    )


def score_trace(
    trace: RunTrace,
    settings: ScoreSettings | None = None,
    followers: list[int] | None = None,
    *,
    details: bool = True,
) -> RunScore:
    """Score every follower (or the 1-based ``followers`` given) of a run.

    With ``details`` (default) each scored follower also gets its :class:`FollowerDetails`. The
    metrics added to the metric table are computed for every scored follower (``RunScore.computed``).
    """
    settings = settings or ScoreSettings()
    n = len(trace.followers)
    if n == 0:
        raise ConfigError(f'{trace.source}: the run has no followers')
    if len(trace.t) < 2:
        raise ConfigError(f'{trace.source}: the run has {len(trace.t)} samples; at least 2 are needed to score it')
    chosen = followers or list(range(1, n + 1))
    for i in chosen:
        if not 1 <= i <= n:
            raise ConfigError(f'{trace.source}: follower {i} does not exist (the run has followers 1..{n})')
    injections = tuple(t for t in trace.injection_times if t >= 0)
    dt = trace.dt
    scores: dict[int, metrics.FollowerScore] = {}
    extended: dict[int, FollowerDetails] = {}
    added = computed_in()
    computed: dict[int, dict[str, float]] = {}
    cfg = scenario_config(trace) if details else None
    offsets = _offsets(cfg if cfg is not None else scenario_config(trace), n, trace.reference.shape[1])
    for i in chosen:
        f = trace.followers[i - 1]
        e = f.position - trace.reference - offsets[i - 1]  # e_i = x_i - x_0 - Delta_i
        series = _series(trace, f, e, i, settings, injections) if added else None
        e = e[:, 0] if e.shape[1] == 1 else e
        u = f.applied_input
        u = u[:, 0] if u.shape[1] == 1 else u
        scores[i] = metrics.score_follower(
            trace.t, e, u, dt, t_d=settings.t_d, eps=settings.eps, t_w=settings.t_w,
            injection_times=injections, st2_variant=settings.st2_variant,
        )
        if details:
            extended[i] = _details(trace, f, e, injections, cfg)
        if series is not None:
            computed[i] = {m.name: _computed(m, series, trace.source) for m in added}
    mean: dict[str, Any] = {k: float(np.mean([getattr(s, k) for s in scores.values()])) for k in PRIMARY_KEYS}
    mean['settled_at_td'] = all(s.settled_at_td for s in scores.values())
    worst = {k: float(np.max([getattr(s, k) for s in scores.values()])) for k in PRIMARY_KEYS}
    for m in added:
        if 'run' in m.views:
            values = [c[m.name] for c in computed.values()]
            mean[m.name] = float(np.mean(values))
            worst[m.name] = float(np.min(values) if m.direction == 'higher' else np.max(values))
    reaching = ({i: c for i, c in reaching_checks(trace, cfg, settings.t_d).items() if i in scores}
                if details else {})
    if reaching:
        for key in ('reaching_time', 'reaching_bound'):
            values = [getattr(c, key) for c in reaching.values()]
            mean[key], worst[key] = float(np.mean(values)), float(np.max(values))
    sync = None
    if n >= 2:
        positions = np.stack([f.position for f in trace.followers])
        if positions.shape[2] == 1:
            positions = positions[:, :, 0]
        sync = metrics.sync_error(positions)
    evaluated = int(trace.metrics_config.get('follower', 1) or 1)
    return RunScore(
        source=trace.source,
        scenario=trace.metadata.get('scenario', '?'),
        controller=trace.metadata.get('controller', '?'),
        settings=settings,
        followers=scores,
        mean=mean,
        sync=sync,
        evaluated=evaluated if evaluated in scores else chosen[0],
        status=trace.metadata.get('status', 'completed'),
        details=extended,
        seed=str(trace.metadata.get('seed', '?')),
        worst=worst,
        reaching=reaching,
        realtime=realtime_record(trace.metadata),
        estimator=({i: c for i, c in estimator_convergence(trace).items() if i in scores} if details else {}),
        computed=computed,
        measured=trace.measured,
    )


def _computed(metric: Metric, series: metrics.FollowerSeries, source: str) -> float:
    """The value of an added metric for one follower; a MetricError naming it when its function fails."""
    def where() -> str:
        return (f'metric {metric.name!r} (package {metrics.METRICS.package(metric.name)}) on follower '
                f'{series.follower} of {source}')

    try:
        value = metric.compute(series)
    except Exception as exc:  # noqa: BLE001 - any failure of another package's function is one line
        raise MetricError(f'{where()} failed: {type(exc).__name__}: {exc}') from exc
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise MetricError(f'{where()} returned {type(value).__name__} {value!r:.60}, not a number')
    return float(value)


def _read_only(a: np.ndarray) -> np.ndarray:
    view = np.asarray(a, dtype=float).view()
    view.flags.writeable = False
    return view


def _series(trace: RunTrace, f: FollowerTrace, e: np.ndarray, follower: int, settings: ScoreSettings,
            injections: tuple[float, ...]) -> metrics.FollowerSeries:
    """What a computed metric gets of follower ``follower`` (``e``: its (K, n) tracking error)."""
    return metrics.FollowerSeries(t=_read_only(trace.t), e=_read_only(e), u=_read_only(f.applied_input),
                                  command=_read_only(f.command), dt=float(trace.dt), eps=settings.eps,
                                  t_w=settings.t_w, t_d=settings.t_d, injection_times=injections, follower=follower)


def _offsets(cfg: dict[str, Any] | None, n: int, nj: int) -> np.ndarray:
    """The scenario's formation offsets ``Delta_i`` (n, nj), zeros when it has none."""
    raw = (cfg or {}).get('offsets')
    try:
        out = np.array([[float(v) for v in (row if isinstance(row, list) else [row] * nj)] for row in raw])
    except (TypeError, ValueError):
        return np.zeros((n, nj))
    return out if out.shape == (n, nj) else np.zeros((n, nj))


MEASURED_NOTE = ('measured: the bag has no plant_state (a run of real arms), so the states are the measured '
                 'joint_states and the input is the command')
"""The line ``hydrosync score`` prints above the table of a bag scored from its measured states."""


def format_table(score: RunScore) -> str:
    """Plain-text table: one row per follower, then the mean and the worst follower; the reaching
    check below for laws with a finite-time bound. The added metrics of the ``run`` view follow the
    paper's, headed by their label."""
    added = [m for m in computed_in('run') if any(m.name in c for c in score.computed.values())]
    head = (f'{"follower":>8}  {"RMSE":>9}  {"[0,t_d)":>9}  {"[t_d,T]":>9}  {"ST1 [s]":>8}  {"ST2 [s]":>8}  '
            f'{"E=∫u²dt":>10}  {"‖u‖L2":>8}  {"peak|e|":>9}' + ''.join(f'  {m.label:>{_width(m)}}' for m in added))
    lines = [f'{score.scenario} / {score.controller}  ({score.source})']
    if score.measured:
        lines.append(MEASURED_NOTE)
    lines += [head, '-' * len(head)]

    def fmt(v: float, width: int, prec: int) -> str:
        return f'{"NaN" if v is None else number(v, f".{prec}f"):>{width}}'

    def row(label: str, vals: dict[str, float]) -> str:
        return (f'{label:>8}  {fmt(vals["rmse"], 9, 5)}  {fmt(vals["rmse_transient"], 9, 5)}  '
                f'{fmt(vals["rmse_recovery"], 9, 5)}  {fmt(vals["st1"], 8, 3)}  {fmt(vals["st2"], 8, 3)}  '
                f'{fmt(vals["energy_u2"], 10, 3)}  {fmt(vals["energy_l2"], 8, 3)}  {fmt(vals["peak_error"], 9, 5)}'
                + ''.join(f'  {_cell(vals.get(m.name), m):>{_width(m)}}' for m in added))

    for i, s in score.followers.items():
        mark = '*' if i == score.evaluated else ' '
        lines.append(row(f'{mark}{i}', {**{k: getattr(s, k) for k in PRIMARY_KEYS}, **score.computed.get(i, {})}))
    if len(score.followers) > 1:
        lines.append(row('mean', score.mean))
        if score.worst:
            lines.append(row('worst', score.worst))
    unsettled = [i for i, s in score.followers.items() if not s.settled_at_td]
    if unsettled:
        lines.append(f'ST2 NaN for follower(s) {unsettled}: not settled before t_d, so there is no recovery to time')
    if score.sync is not None:
        lines.append(f'sync error between followers: max {score.sync.max_error:.5f}, rms {score.sync.rms_error:.5f}')
    lines.append(f'* the scenario\'s metrics.follower; [0,t_d) and [t_d,T]: RMS before and after the disturbance '
                 f'instant; eps={score.settings.eps:g}, T_w={score.settings.t_w:g} s, t_d={score.settings.t_d:g} s')
    for i, c in score.reaching.items():
        verdict = ('no guarantee: the residual exceeds the switching gain' if not math.isfinite(c.reaching_bound)
                   else ('VIOLATED' if c.violated else 'within'))
        nominal = ' (exceeds the bound without residual)' if c.nominal_violated else ''
        lines.append(f'follower {i} reaching |s| <= phi: {number(c.reaching_time, ".3f")} s from t = '
                     f'{c.t0:g} s; bound {number(c.reaching_bound, ".3f")} s with the residual '
                     f'{number(c.reaching_residual, ".3g")} that acted ({verdict}), '
                     f'{number(c.reaching_bound_nominal, ".3f")} s without{nominal}')
    for i, c in score.estimator.items():
        within = ('no bound within the run' if not math.isfinite(c.bound)
                  else ('within' if math.isfinite(c.time) and c.time <= c.bound else 'BEYOND the bound'))
        lines.append(f'follower {i} leader estimate within {c.tolerance:g}: from t = {number(c.time, ".3f")} s; '
                     f'bound {number(c.bound, ".3f")} s ({within}); largest error after '
                     f'{number(c.error_after, ".3g")}')
    rt = score.realtime
    if rt.get('plant') == 'external':
        lines.append(f'external plant: {rt["steps"]} periods; per follower, periods without a state of their own '
                     f'{rt["skipped"]}, zero commands of the state watchdog {rt["watchdog_zero"]}')
    elif rt:
        lines.append(f'realtime: late periods {rt["late_periods"]} of {rt["steps"]} ({100.0 * rt["late_share"]:.2f} %), '
                     f'valves centred on {", ".join(str(n) for n in rt["centred"])} steps (followers 1-'
                     f'{len(rt["centred"])}), sim time slipped {rt["slipped_steps"]} steps')
    if score.status != 'completed':
        lines.append(f'run status: {score.status}')
    return '\n'.join(lines)


def _width(metric: Metric) -> int:
    return max(len(metric.label), 9)


def _cell(v: float | None, metric: Metric) -> str:
    return 'NaN' if v is None else number(v, metric.format)


def _num(v: float | None, spec: str = '.4g') -> str:
    return '-' if v is None else number(v, spec)


def format_details(score: RunScore) -> str:
    """Plain-text block of the actuator, event, per-injection, pair and pressure metrics."""
    if not score.details:
        return ''
    head = (f'{"follower":>8}  {"sat.share":>9}  {"clipped":>8}  {"TV(u) [1/s]":>11}  {"TV(cmd) [1/s]":>13}  '
            f'{"events":>7}')
    lines = [head, '-' * len(head)]
    for i, d in score.details.items():
        mark = '*' if i == score.evaluated else ' '
        lines.append(f'{mark + str(i):>8}  {_num(d.saturation_share):>9}  {_num(d.clipped_share):>8}  '
                     f'{_num(d.chattering.overall):>11}  {_num(d.chattering_command.overall):>13}  '
                     f'{_num(d.events, ".0f"):>7}')
    notes = sorted({d.saturation_note for d in score.details.values() if d.saturation_note})
    lines.extend(f'saturation share: n/a, {n}' for n in notes)
    first = next(iter(score.details.values()))
    if first.peak_per_injection:
        times = score.followers[next(iter(score.details))].injection_times
        lines.append('per injection t_j [s]: ' + '  '.join(f'{t:g}' for t in times))
        for i, d in score.details.items():
            st2 = score.followers[i].st2_per_injection
            lines.append(f'  follower {i}: ST2 [s] ' + ' '.join(_num(v, '.3f') for v in st2)
                         + ' | peak|e| ' + ' '.join(_num(p.value, '.4g') for p in d.peak_per_injection))
    for i, j, mx, rms in score.sync_pairs():
        lines.append(f'sync pair {i}-{j}: max {mx:.5f}, rms {rms:.5f}')
    for i, d in score.details.items():
        if d.pressure is not None:
            p = d.pressure
            lines.append(f'follower {i} chamber pressures: peak {p.peak_overall / 1e6:.3f} MPa ({p.peak_name}); '
                         f'at supply {p.time_at_supply_any:.4g} s, at tank {p.time_at_tank_any:.4g} s, '
                         f'at either {p.time_at_limit_any:.4g} s (P_s {p.p_supply / 1e6:g} MPa, '
                         f'P_r {p.p_tank / 1e6:g} MPa, band ±{p.tol / 1e3:g} kPa)')
        elif d.pressure_note:
            lines.append(f'follower {i} chamber pressures: {d.pressure_note}')
    return '\n'.join(lines)
