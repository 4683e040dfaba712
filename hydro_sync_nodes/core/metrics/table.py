"""The metric table: one entry per metric, and every list of metrics the package prints derived from it.

An entry (:class:`Metric`) holds a metric's name, Markdown label, unit, number format, the
definition ``hydrosync score --explain`` prints, the column help of ``results.md``, the direction
in which it is better (it is ranked when that is given) and the views it appears in
(:data:`VIEWS`). Each list of names (the columns of the comparison rows, of the per-follower
score table, of the cross-bag table, the ranked metrics, the definitions ...) is the table
filtered by a view, in table order: :func:`names_in`.

The table is a registry (:data:`METRICS`, kind ``'metric'``): the built-in entries below, then
those other packages declare in the entry-point group ``hydro_sync_nodes.metrics`` (the entry
point's object is a :class:`Metric`) and those :func:`register` adds in-process. The metrics of
this table so far are computed by the scorer's own code; a new one, here or in another package,
carries a ``compute`` function of one follower's recorded series (:class:`FollowerSeries`), which
the scorer calls for every follower: adding a metric is one entry and its function. For example::

    def mean_abs_error(s: FollowerSeries) -> float:
        return float(np.mean(np.linalg.norm(s.e, axis=1)))

    register(Metric('mean_abs_error', label='MAE', unit='[e]', format='.5f', direction='lower',
                    help='mean of |e| over the run, mean over followers',
                    definition='Mean absolute tracking error (1/K) * sum_k |e_k|. Unit: that of e.',
                    compute=mean_abs_error), package='my_metrics')
"""
from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..plugins import BUILTIN_PACKAGE, Registry

__all__ = ['BUILTIN_METRICS', 'DEFAULT_VIEWS', 'METRICS', 'METRIC_DEFINITIONS', 'VIEWS', 'FollowerSeries', 'Metric',
           'MetricError', 'computed_in',
           'definitions', 'directions', 'metrics_in', 'names_in', 'register']

VIEWS: dict[str, str] = {
    'run': 'mean and worst over the followers in the score of a run (JSON, the mean and worst rows of the '
           'score tables) and a column of the text table of `hydrosync score`',
    'comparison': 'a column of the comparison rows (results.csv, .json, .md): the mean over the followers',
    'comparison_lists': 'a list column of the comparison rows: one value per follower',
    'follower': 'a column of the per-follower score table (`hydrosync score --csv/--md`)',
    'details': 'a scalar of the actuator, event and pressure details of a follower',
    'cross_bag': 'a column of the cross-bag table (one row per run: the mean over its followers); ranked '
                 'within each scenario when the metric has a direction',
    'cross_bag_text': 'also a column of the cross-bag table in the text output',
    'study': 'summarized per arm of a study (summary.csv: mean and bootstrap interval) and plotted',
}
"""Where a metric appears: the view names of :attr:`Metric.views`."""

DEFAULT_VIEWS = ('run', 'comparison', 'follower', 'cross_bag', 'cross_bag_text')
"""The views of an entry that names none: every table a per-follower scalar fits."""

_COMPUTED_VIEWS = frozenset((*DEFAULT_VIEWS, 'study'))


class MetricError(ConfigError):
    """An added metric's function failed or gave no number: the whole command stops (one line naming it)."""


@dataclass(frozen=True)
class FollowerSeries:
    """What the ``compute`` function of a metric gets: one follower's recorded series and the score settings.

    Arrays are read-only; the sample axis comes first.

    Attributes:
        t: (K,) sample stamps [s], strictly increasing.
        e: (K, n_joints) tracking error e = x_i - x_0 - Delta_i (one column on the position stage).
        u: (K, n_inputs) input that reached the plant (after saturation and rate limit).
        command: (K, n_inputs) controller command (before the actuator).
        dt: control period [s].
        eps: tolerance band (unit of e); t_w: dwell window [s]; t_d: disturbance instant [s].
        injection_times: the disturbance injection instants [s] (empty without injections).
        follower: 1-based number of the follower.
    """

    t: np.ndarray
    e: np.ndarray
    u: np.ndarray
    command: np.ndarray
    dt: float
    eps: float
    t_w: float
    t_d: float
    injection_times: tuple[float, ...] = ()
    follower: int = 1


@dataclass(frozen=True)
class Metric:
    """One entry of the metric table.

    Attributes:
        name: the metric's key in every table, JSON and CSV.
        label: Markdown column label (default: the name).
        unit: unit of the value (``[e]``: that of the tracking error, ``[x]``: of the positions,
            ``[u]``: of the input; empty: a share, count, flag or text).
        format: format spec of the value in human tables (``'.5f'``).
        definition: the exact definition ``hydrosync score --explain`` prints (None: a column
            without one of its own).
        help: what the column means, one line (``results.md`` and the ``columns`` of ``results.json``).
        direction: ``'lower'`` or ``'higher'`` is better; None: not ranked.
        views: where it appears, names of :data:`VIEWS`.
        compute: of an added metric, its value for one follower from a :class:`FollowerSeries`
            (a float; NaN: undefined); None for the built-in metrics, which the scorer computes itself.

    Raises:
        ConfigError: a field is not valid (unknown view, direction or format, no definition for a
            computed metric).
    """

    name: str
    label: str = ''
    unit: str = ''
    format: str = '.4g'
    definition: str | None = None
    help: str = ''
    direction: str | None = None
    views: tuple[str, ...] = DEFAULT_VIEWS
    compute: Callable[[FollowerSeries], float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, 'views', tuple(self.views))
        if not self.label:
            object.__setattr__(self, 'label', self.name)
        problem = _problem(self)
        if problem:
            raise ConfigError(problem)


def _problem(m: Metric) -> str | None:
    """Why ``m`` is not a valid entry (None: it is)."""
    if not isinstance(m.name, str) or not m.name.isidentifier():
        return f'metric name must be an identifier, got {m.name!r}'
    where = f'metric {m.name!r}'
    unknown = [v for v in m.views if v not in VIEWS]
    if unknown:
        return f'{where}: unknown view {unknown[0]!r}; expected some of {list(VIEWS)}'
    if 'cross_bag_text' in m.views and 'cross_bag' not in m.views:
        return f"{where}: view 'cross_bag_text' needs 'cross_bag'"
    if m.direction not in ('lower', 'higher', None):
        return f"{where}: direction must be 'lower', 'higher' or None, got {m.direction!r}"
    try:
        format(1.0, m.format)
    except (TypeError, ValueError):
        return f'{where}: format {m.format!r} is not a format spec of a number'
    if m.definition is not None and not (isinstance(m.definition, str) and m.definition.strip()):
        return f'{where}: definition must be a non-empty text or None'
    if m.compute is not None:
        if not callable(m.compute):
            return f'{where}: compute must be a function of a FollowerSeries'
        if not m.definition:
            return f'{where}: a computed metric needs a definition (hydrosync score --explain prints it)'
        extra = sorted(set(m.views) - _COMPUTED_VIEWS)
        if extra:
            return f'{where}: a computed metric can appear in {sorted(_COMPUTED_VIEWS)}, not in {extra[0]!r}'
    return None


def _check_plugin(item: Any) -> str | None:
    if not isinstance(item, Metric):
        return f'{item!r} is not a hydro_sync_nodes.core.metrics.Metric'
    if item.compute is None:
        return f'metric {item.name!r} has no compute function'
    return None


METRICS: Registry[Metric] = Registry('metric', lambda m: m.name, _check_plugin)
"""Registry: name -> :class:`Metric` (built in, then the ``hydro_sync_nodes.metrics`` entry points)."""


def register(metric: Metric, package: str = BUILTIN_PACKAGE) -> Metric:
    """Add a computed metric to the table (after every earlier one); ``package`` names where it comes from.

    Raises:
        ConfigError: it is not a :class:`Metric` with a ``compute`` function, or its name is taken
            (the message names both packages).
    """
    problem = _check_plugin(metric)
    if problem:
        raise ConfigError(problem)
    return METRICS.register(metric, package)


BUILTIN_METRICS: tuple[Metric, ...] = (
    Metric(
        'rmse', label='RMSE', unit='[e]', format='.5f', direction='lower',
        views=('run', 'comparison', 'follower', 'cross_bag', 'cross_bag_text', 'study'),
        help=('RMSE of the original tracking error e = x_i - x_0 - Delta_i over the whole run, mean over '
              'followers'),
        definition=(
            'Root-mean-square tracking error over the whole record, RMSE = sqrt((1/K) * sum_k |e_k|^2), '
            'where e_k = x_i - x_0 - Delta_i is the original (not consensus) error of the evaluated '
            'follower at sample k and K the number of samples. For a vector error (angle stage, '
            'shape (K, n)) |e_k| is the Euclidean norm over joints, so RMSE = sqrt((1/K) * sum_k sum_j '
            'e_kj^2). Unit: that of e ([m] position stage, [rad] angle stage). Never NaN for a valid record.'),
    ),
    Metric(
        'rmse_transient', label='RMSE [0, t_d)', unit='[e]', format='.5f', direction='lower',
        views=('run', 'comparison', 'follower', 'cross_bag'),
        help=('RMS of e before the disturbance instant t_d (the start from the initial offsets), mean over '
              'followers'),
        definition=(
            'RMS of |e| over the samples before the disturbance instant t_d: sqrt((1/K_t) * sum_{t_k < t_d} '
            '|e_k|^2). It measures the start (the initial offsets) and ranks the initial transient. Unit: that '
            'of e. NaN without samples before t_d.'),
    ),
    Metric(
        'rmse_recovery', label='RMSE [t_d, T]', unit='[e]', format='.5f', direction='lower',
        views=('run', 'comparison', 'follower', 'cross_bag', 'study'),
        help='RMS of e from t_d on (the tracking under the disturbances), mean over followers',
        definition=(
            'RMS of |e| over the samples at or after t_d: sqrt((1/K_r) * sum_{t_k >= t_d} |e_k|^2), the '
            'tracking under the disturbances. rmse^2 K = rmse_transient^2 K_t + rmse_recovery^2 K_r. Unit: '
            'that of e. NaN without samples at or after t_d.'),
    ),
    Metric(
        'settled_at_td', unit='', views=('follower',),
        definition='True if the follower settled before t_d (ST1 finite): only then is ST2 a recovery time.',
    ),
    Metric(
        'settling_time', unit='s', views=(),
        definition=(
            'Settling instant: the earliest sample stamp t_k with start <= t_k <= end such that '
            'ok(t_k) holds, where ok(t) means |e(t_j)| <= eps for every sample t_j in [t, t + T_w] '
            '(band boundary inclusive, eps = 0.025, T_w = 1 s by default). A window must fit in the '
            'record (t + T_w <= t_end); windows running past the last sample are not admissible. '
            'Stamps within tol = 1e-6 * min(diff(t)) (plus a few ulps) of a window edge count as on '
            'the edge. Unit: [s], absolute (same time base as t). NaN if no sample qualifies.'),
    ),
    Metric(
        'st1', label='ST1 [s]', unit='s', format='.3f', direction='lower',
        views=('run', 'comparison', 'follower', 'cross_bag', 'cross_bag_text'),
        help=('initial convergence time (enters and stays in |e| <= eps for T_w before t_d), mean over '
              'followers; NaN: a follower did not settle'),
        definition=(
            'Initial-convergence time ST1 = min{t_k in [t_0, t_d - T_w] : ok(t_k)} - t_0, with ok as '
            'in settling_time, t_0 the start of the run (the first stamp unless given) and t_d the '
            'disturbance instant (3 s by default), so the dwell window must end before the disturbance '
            'acts. Unit: [s]. NaN if the error has not settled before the disturbance.'),
    ),
    Metric(
        'st2', label='ST2 [s]', unit='s', format='.3f', direction='lower',
        views=('run', 'comparison', 'follower', 'cross_bag', 'cross_bag_text', 'study'),
        help=('recovery time after t_d (first time after t_d the error stays in the band for T_w, minus t_d), '
              'mean over followers; NaN: a follower never settles, or had not settled before t_d'),
        definition=(
            'Post-disturbance recovery time ST2 = min{t_k >= t_d : ok(t_k)} - t_d (variant '
            '"first_entry", the spec definition). It is 0 when the error stays in the band during '
            '[t_d, t_d + T_w], and NaN when it never settles with a full dwell window before the end '
            'of the record (t_k <= t_end - T_w). Differences within the time tolerance of 0 are '
            'reported as exactly 0. NaN, with st2_reason, for a follower that had not settled before t_d '
            '(ST1 NaN): its error never was in the band, so the time would measure the end of its start-up, '
            'not a recovery. Unit: [s].'),
    ),
    Metric(
        'st2_first_exit', unit='s', views=(),
        definition=(
            'ST2 measured from the first exit from the band after t_d (variant "first_exit"): '
            'ST2_exit = min{t_k >= t_x : ok(t_k)} - t_x, where t_x is the first sample at or after t_d '
            'with |e| > eps. Equivalently ST2_exit = ST2 - (t_x - t_d) when the error leaves the band '
            'before it settles; otherwise ST2_exit = ST2 (in particular 0 when ST2 = 0: an exit after a '
            'completed dwell window is not attributed to this disturbance). NaN when ST2 is NaN. Unit: [s].'),
    ),
    Metric(
        'st2_reason', unit='', views=('follower',),
        definition=(
            'Why st2 is NaN for a follower whose record goes past t_d: it had not settled before t_d. '
            'Absent (null) otherwise.'),
    ),
    Metric(
        'st2_max', label='ST2 worst [s]', unit='s', format='.3f', direction='lower',
        views=('comparison', 'follower', 'cross_bag', 'cross_bag_text'),
        help='worst ST2 over every disturbance injection instant',
        definition=(
            'Worst-case recovery max_j ST2_j over the per-injection values. NaN if any injection '
            'never settles, and NaN when no injection instants were given. Unit: [s].'),
    ),
    Metric(
        'energy_u2', label='E = ∫u²dt', unit='[u]^2 s', format='.3f', direction='lower',
        views=('run', 'comparison', 'follower', 'cross_bag', 'cross_bag_text', 'study'),
        help='control energy ∫u²dt of the input that reached the plant (after saturation/rate limit)',
        definition=(
            'Control energy E = integral of u^2 dt, approximated by the rectangle rule '
            'E = sum_k dt_k * |u_k|^2 with dt_k = T_s (the control period) unless per-sample widths are '
            'given. For a vector input (shape (K, m)) |u_k|^2 sums the squares of all components. '
            'Unit: [u]^2 * s (normalised valve command: s). This is the primary energy figure of the '
            'comparison tables. Never NaN for a valid record.'),
    ),
    Metric(
        'energy_l2', label='‖u‖L2 = √E', unit='[u] s^(1/2)', format='.4f', direction='lower',
        views=('run', 'comparison', 'follower', 'cross_bag'),
        help='its square root, the L2 norm of u',
        definition=(
            'L2 norm of the control input, ||u||_L2 = sqrt(energy_u2) = sqrt(sum_k dt_k * |u_k|^2). '
            'Unit: [u] * s^(1/2). Reported next to energy_u2 because the source does not say which of '
            'the two it tabulated. Never NaN for a valid record.'),
    ),
    Metric(
        'peak_error', label='peak \\|e\\|', unit='[e]', format='.5f', direction='lower',
        views=('run', 'comparison', 'follower', 'cross_bag', 'cross_bag_text', 'study'),
        help='peak |e| at or after t_d, mean over followers',
        definition=(
            'Peak absolute error max |e_k| over the samples with t_k >= t_d (t_d inclusive; over the '
            'whole record when no instant is given). Vector errors use the per-sample Euclidean norm. '
            'Unit: that of e. NaN if no sample lies at or after t_d.'),
    ),
    Metric(
        'peak_time', unit='s', views=('follower',),
        definition=(
            'Stamp t_k of the peak absolute error (the earliest one on ties). Unit: [s], absolute. '
            'NaN when peak_error is NaN.'),
    ),
    Metric(
        'reaching_time', unit='s', views=('follower',),
        definition=(
            'For laws with a finite-time reaching bound (FTSMC): the first instant, from the step at which '
            'the follower had all its information (every neighbour and, if pinned, the leader), after which '
            '|s| stays within the boundary layer phi of the reaching term until t_d, measured from that step. '
            'From the controller diagnostic s. Unit: [s]. NaN if |s| never enters and stays.'),
    ),
    Metric(
        'reaching_bound', unit='s', views=('follower',),
        definition=(
            'The finite-time reaching bound of spec 3.4 for the same follower: T <= ln(1 + kappa2 |s(0)| / '
            'kappa1) / kappa2 with kappa1 = K1_0 - Delta, kappa2 = K2, s(0) at the step the follower had all '
            'its information, and Delta the residual measured over the reaching interval (the disturbance '
            'divided by the nominal mass and the neighbours\' acceleration that the law did not know, weighted '
            'by a_ij / d_i). inf when kappa1 <= 0 (no guarantee). Unit: [s]; reaching_time > reaching_bound '
            'is a violation of the claim.'),
    ),
    Metric(
        'reaching_bound_nominal', unit='s', views=('follower',),
    ),
    Metric(
        'saturation_limit', unit='[u]', views=('follower', 'details'),
        definition=(
            'The actuator saturation |u| <= u_sat of the scenario (nonideal.saturation), read from the '
            'resolved scenario recorded in the bag. Null when the scenario has none (inf). Unit: [u].'),
    ),
    Metric(
        'saturation_share', unit='', views=('follower', 'details', 'cross_bag'),
        definition=(
            'Fraction of samples at which the applied input is at the actuator saturation limit: '
            '(1/K) * #{k : max_j |u_kj| >= u_sat * (1 - 1e-9)}, with u the input that reached the plant '
            '(after saturation and rate limit) and u_sat the scenario\'s nonideal.saturation. A sample of '
            'a vector input counts once if any channel is at the limit. Unitless, in [0, 1]. Not '
            'defined (reported as null with the reason) when the scenario has no saturation (u_sat = inf).'),
    ),
    Metric(
        'clipped_share', unit='', views=('follower', 'details', 'cross_bag'),
        definition=(
            'Fraction of samples at which the controller command differs from the applied input, i.e. '
            'the actuator clipped it by saturation or rate limit: (1/K) * #{k : exists j with '
            '|c_kj - u_kj| > 1e-12 * |c_kj|}, c the command and u the applied input. Unitless, in [0, 1]; '
            '0 for an ideal actuator.'),
    ),
    Metric(
        'chattering', unit='[u]/s', direction='lower',
        views=('follower', 'details', 'cross_bag', 'cross_bag_text'),
        definition=(
            'Chattering index of the applied input: total variation per second, per input channel j '
            'TV_j = sum_{k=0}^{K-2} |u_{k+1,j} - u_kj| / (t_{K-1} - t_0); overall = sum_j TV_j (the total '
            'variation in the 1-norm). Unit: [u]/s. chattering_command is the same index of the '
            'controller command before the actuator.'),
    ),
    Metric(
        'chattering_command', unit='[u]/s', views=('follower', 'details'),
        definition=(
            'Chattering index of the controller command c (before saturation and rate limit), defined '
            'as chattering with c in place of u: sum_j sum_k |c_{k+1,j} - c_kj| / (t_{K-1} - t_0). Unit: [u]/s.'),
    ),
    Metric(
        'events', label='events', unit='', format='.0f',
        views=('comparison', 'follower', 'details', 'cross_bag'),
        help='ETASMC only: final value of the cumulative event counter (updates of the held command)',
        definition=(
            'Number of controller events (ETASMC: updates of the held command): the last value of the '
            'diagnostics column named "events". Null when the controller has no such column.'),
    ),
    Metric(
        'rmse_worst', label='RMSE worst', unit='[e]', format='.5f', views=('comparison', 'study'),
        help="the largest RMSE of the run's followers",
    ),
    Metric(
        'rmse_recovery_worst', label='RMSE [t_d, T] worst', unit='[e]', format='.5f', views=('comparison',),
        help="the largest recovery RMS of the run's followers",
    ),
    Metric(
        'settled_share', label='settled', unit='', format='.2f', views=('comparison',),
        help='share of the followers that settled before t_d (ST1 finite)',
    ),
    Metric(
        'sync_max', unit='[x]', direction='lower', views=('follower', 'cross_bag'),
        definition=(
            'Synchronization error between followers: max over sample k and pairs i < j of '
            '|(x_i,k - Delta_i) - (x_j,k - Delta_j)| (Euclidean norm over joints for vector states). '
            'It is 0 for identical followers and equals the offset for two followers that differ by a '
            'constant. Unit: that of x. Requires at least two followers.'),
    ),
    Metric(
        'sync_rms', unit='[x]', direction='lower', views=('follower', 'cross_bag', 'cross_bag_text'),
        definition=(
            'RMS synchronization error sqrt(mean over k and pairs i < j of |(x_i,k - Delta_i) - '
            '(x_j,k - Delta_j)|^2). The per-pair values (max and RMS over time, symmetric N x N '
            'matrices with zero diagonal) are also reported. Unit: that of x.'),
    ),
    Metric(
        'sync_pairs', unit='[x]', views=(),
        definition=(
            'Synchronization error of each follower pair i < j separately: max over k and RMS over k of '
            '|(x_i,k - Delta_i) - (x_j,k - Delta_j)| (the off-diagonal entries of the pairwise '
            'matrices of sync_max / sync_rms). Unit: that of x. Requires at least two followers.'),
    ),
    Metric(
        'consensus_error', unit='[x]', views=(),
        definition=(
            'Local neighbourhood (consensus) error of follower i, eps_i = sum_j a_ij [(x_i - Delta_i) - '
            '(x_j - Delta_j)] + b_i (x_i - x_0 - Delta_i), i.e. eps = ((L + B) kron I_n) delta with '
            'delta_i = x_i - x_0 - Delta_i (spec 1.2). A signal with the shape of the positions, not a '
            'scalar; its RMS or peak is taken with the functions above. Unit: that of x.'),
    ),
    Metric(
        'pressure_peak', unit='Pa', views=('follower', 'details'),
        definition=(
            'Peak chamber pressure max_k max_c P_c,k over the chamber-pressure internals of the plant '
            '(internal names p1, p2, p1/<joint>, ... or containing "pressure"). Unit: [Pa]. Only for '
            'plants that record chamber pressures.'),
    ),
    Metric(
        'time_at_supply', unit='s', views=('follower', 'details'),
        definition=(
            'Time spent at the supply-pressure limit: dt * #{k : max_c P_c,k >= P_s - tol}, tol = 1e-3 * '
            '(P_s - P_r), with P_s, P_r the supply and tank pressures of the plant parameters '
            '(rectangle rule, dt the control period). Per chamber it counts that chamber only. Unit: [s].'),
    ),
    Metric(
        'time_at_tank', unit='s', views=('follower', 'details'),
        definition=(
            'Time spent at the tank-pressure limit: dt * #{k : min_c P_c,k <= P_r + tol}, tol as in '
            'time_at_supply. Unit: [s].'),
    ),
    Metric(
        'time_at_pressure_limit', unit='s', views=('follower', 'details'),
        definition=(
            'Time during which any chamber is at either pressure limit: dt * #{k : exists c with '
            'P_c,k >= P_s - tol or P_c,k <= P_r + tol}. Unit: [s].'),
    ),
    Metric(
        'late_share', unit='', views=('follower',),
        definition=(
            'Realtime runs only: share of control periods in which at least one arm had no command of its '
            'own step in time (held its last one) or had its valve centred, over the steps integrated. '
            'A run above the scenario\'s realtime.late_tolerance (default 0.01) ends degraded.'),
    ),
    Metric(
        'centred_steps', unit='', views=('follower',),
        definition=(
            'Realtime runs only: steps in which this follower\'s valve was centred (command 0) by the plant '
            'because its command stream missed its deadline or its node was lost. Any such step makes '
            'the run degraded.'),
    ),
    Metric(
        'injection_times', unit='s', views=('follower',),
    ),
    Metric(
        'st2_per_injection', unit='s', views=('follower',),
        definition=(
            'ST2 evaluated separately for each disturbance injection instant (3, 6, 9, 12, 15 s in '
            'scenario S0), each measured from its own instant with the chosen variant. By default '
            'the dwell window may run past the next injection, up to the end of the record, exactly '
            'as for the scalar ST2; with the segment option the window must end by the next '
            'injection (NaN if the follower has not recovered by then). Unit: [s], one value per '
            'injection. Each value is NaN under the ST2 rules.'),
    ),
    Metric(
        'peak_per_injection', unit='[e]', views=('follower',),
        definition=(
            'Peak absolute error after each disturbance injection: for injection j, max |e_k| over the '
            'samples with t_j <= t_k < t_{j+1} (up to the end of the record for the last injection; '
            'boundaries within the time tolerance), and the stamp of that peak. Vector errors use the '
            'per-sample Euclidean norm. Unit: that of e; NaN for a window without samples.'),
    ),
    Metric(
        'chattering_per_channel', unit='[u]/s', views=('follower',),
    ),
    Metric(
        'rmse_per_follower', unit='[e]', views=('comparison_lists',),
    ),
    Metric(
        'rmse_recovery_per_follower', unit='[e]', views=('comparison_lists',),
    ),
    Metric(
        'st1_per_follower', unit='s', views=('comparison_lists',),
    ),
    Metric(
        'energy_per_follower', unit='[u]^2 s', views=('comparison_lists',),
    ),
)
"""The built-in entries, in table order: the order of the columns of every table."""

# Two built-in orders predate the table and differ from its order; they are kept so that every
# output stays as it was. Entries not listed here follow the listed ones in table order.
_EXPLAIN_ORDER = (
    'rmse', 'energy_u2', 'energy_l2', 'settling_time', 'st1', 'st2', 'rmse_transient', 'rmse_recovery',
    'settled_at_td', 'st2_reason', 'reaching_time', 'reaching_bound', 'st2_first_exit', 'st2_per_injection',
    'st2_max', 'peak_error', 'peak_time', 'sync_max', 'sync_rms', 'consensus_error', 'sync_pairs',
    'saturation_share', 'saturation_limit', 'clipped_share', 'chattering', 'chattering_command', 'events',
    'peak_per_injection', 'pressure_peak', 'time_at_supply', 'time_at_tank', 'time_at_pressure_limit',
    'late_share', 'centred_steps',
)
"""Order of the definitions (``hydrosync score --explain``, the ``definitions`` of the JSON outputs)."""
_CROSS_BAG_ORDER = (
    'rmse', 'rmse_transient', 'rmse_recovery', 'st1', 'st2', 'st2_max', 'energy_u2', 'energy_l2', 'peak_error',
    'sync_max', 'sync_rms', 'chattering', 'saturation_share', 'clipped_share', 'events',
)
"""Order of the columns of the cross-bag table (the run's synchronization before the actuator metrics)."""
_VIEW_ORDERS = {'cross_bag': _CROSS_BAG_ORDER, 'cross_bag_text': _CROSS_BAG_ORDER}

for _metric in BUILTIN_METRICS:
    METRICS.register(_metric)
_SCORER_OWN = tuple(m for m in BUILTIN_METRICS if m.compute is None)


def _ordered(entries: Iterable[Metric], order: tuple[str, ...]) -> tuple[Metric, ...]:
    rank = {name: i for i, name in enumerate(order)}
    return tuple(sorted(entries, key=lambda m: rank.get(m.name, len(order))))


def metrics_in(view: str | None = None, *, builtin: bool = False) -> tuple[Metric, ...]:
    """The entries of ``view`` (every entry for None), in table order: the built-in ones, then the
    added ones in the order they were registered.

    Args:
        view: a name of :data:`VIEWS`.
        builtin: only the entries the scorer computes itself: the built-in ones without a ``compute``
            function (the entry points are not read).
    """
    if view is not None and view not in VIEWS:
        raise ValueError(f'unknown view {view!r}; expected one of {list(VIEWS)}')
    entries = _SCORER_OWN if builtin else tuple(METRICS.values())
    return _ordered((m for m in entries if view is None or view in m.views), _VIEW_ORDERS.get(view, ()))


def names_in(view: str | None = None, *, builtin: bool = False) -> tuple[str, ...]:
    """The names of :func:`metrics_in`."""
    return tuple(m.name for m in metrics_in(view, builtin=builtin))


def computed_in(view: str | None = None) -> tuple[Metric, ...]:
    """The entries of ``view`` with a ``compute`` function (added by other packages, or built in that way), in
    table order."""
    return tuple(m for m in metrics_in(view) if m.compute is not None)


def directions(view: str = 'cross_bag', *, builtin: bool = False) -> dict[str, str]:
    """Name -> direction (``'lower'``/``'higher'`` is better) of the ranked entries of ``view``."""
    return {m.name: m.direction for m in metrics_in(view, builtin=builtin) if m.direction is not None}


def definitions(*, builtin: bool = False) -> dict[str, str]:
    """Name -> definition of every entry that has one (what ``hydrosync score --explain`` prints)."""
    entries = BUILTIN_METRICS if builtin else tuple(METRICS.values())
    return {m.name: m.definition for m in _ordered(entries, _EXPLAIN_ORDER) if m.definition is not None}


METRIC_DEFINITIONS: dict[str, str] = definitions(builtin=True)
"""Name -> definition of every built-in metric (:func:`definitions` adds those of other packages)."""
