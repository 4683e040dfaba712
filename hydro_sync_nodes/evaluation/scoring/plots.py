"""Figures of the comparison report (matplotlib, Agg backend: headless, PNG files).

Every function takes plain arrays, writes one PNG and returns its path; matplotlib is imported
lazily so that the rest of the evaluation package does not need it.
"""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

if TYPE_CHECKING:
    from .score import RunScore
    from .trace import RunTrace

__all__ = ['plot_arc', 'plot_arc_estimates', 'plot_diagnostics', 'plot_error_overlay', 'plot_errors', 'plot_inputs',
           'plot_positions', 'plot_pressures', 'plot_recovery', 'plot_run']

_COLORS = ('tab:blue', 'tab:orange', 'tab:green', 'tab:red', 'tab:purple', 'tab:brown', 'tab:pink', 'tab:olive')
_STYLES = ('-', '--', '-.', ':')

_DPI = 110


def _pyplot():
    import matplotlib

    matplotlib.use('Agg', force=True)
    import matplotlib.pyplot as plt

    return plt


def plot_arc(
    path: str | Path,
    t: np.ndarray,
    errors: np.ndarray,
    joint_names: Sequence[str],
    theta_hat: np.ndarray,
    theta_obs: np.ndarray,
    true_payload: float,
    *,
    late_after: float | None = None,
    title: str = 'B0: observer-based ARC of the 3-DOF arm',
) -> Path:
    """Tracking errors per joint and the payload estimates against the true payload.

    Args:
        path: PNG file to write.
        t: (K,) time [s].
        errors: (K, 3) joint tracking errors ``q - q_d`` [rad] (plotted in mrad).
        joint_names: the three joint names.
        theta_hat: (K,) controller payload estimate [kg].
        theta_obs: (K,) observer payload estimate [kg].
        true_payload: simulated payload [kg].
        late_after: draw a marker line at this time [s] (start of the "late" window).
    """
    plt = _pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    e_mrad = np.asarray(errors) * 1e3
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.6), sharex=True, constrained_layout=True)
    colors = ('tab:blue', 'tab:orange', 'tab:green')
    ax = axes[0]
    for k, name in enumerate(joint_names):
        ax.plot(t, e_mrad[:, k], color=colors[k], lw=0.9, label=f'{name}: peak {np.max(np.abs(e_mrad[:, k])):.2f} mrad')
    ax.axhline(0.0, color='0.6', lw=0.6)
    ax.set_ylabel('error $q - q_d$ [mrad]')
    ax.set_title(f'{title}\njoint tracking errors')
    ax.legend(loc='upper right', fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[1]
    floor = 1e-2
    for k, name in enumerate(joint_names):
        ax.semilogy(t, np.maximum(np.abs(e_mrad[:, k]), floor), color=colors[k], lw=0.7, label=name)
    if late_after is not None:
        ax.axvline(late_after, color='0.3', ls='--', lw=0.8, label=f't = {late_after:g} s (late window starts)')
    ax.set_ylim(bottom=floor)
    ax.set_ylabel('|error| [mrad] (log)')
    ax.set_title('joint tracking errors, magnitude on a log scale')
    ax.legend(loc='upper right', fontsize=8, ncol=2)
    ax.grid(alpha=0.3, which='both')
    ax = axes[2]
    ax.plot(t, theta_hat, color='tab:red', lw=1.2, label=r'controller $\hat\theta_1$ (final %.2f kg)' % theta_hat[-1])
    ax.plot(t, theta_obs, color='tab:purple', lw=1.2, ls='-.',
            label=r'observer $\hat\theta_{o1}$ (final %.2f kg)' % theta_obs[-1])
    ax.axhline(true_payload, color='k', ls='--', lw=1.0, label=f'true payload {true_payload:g} kg')
    ax.set_ylabel('payload estimate [kg]')
    ax.set_xlabel('time [s]')
    ax.set_title('payload estimates')
    ax.legend(loc='lower right', fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_xlim(float(t[0]), float(t[-1]))
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return path



def plot_arc_estimates(
    path: str | Path,
    t: np.ndarray,
    beta: np.ndarray,
    true_beta: float,
    beta_bounds: tuple[float, float],
    torques: Mapping[str, np.ndarray],
    observer_torques: Mapping[str, np.ndarray],
    clamped: np.ndarray,
    *,
    true_torque: float | None = 0.0,
    title: str = 'B0: ARC parameter estimates',
) -> Path:
    """The bulk-modulus estimate between its bounds and the lumped-torque estimates, with the time
    any chamber sits at a pressure clamp shaded.

    Args:
        path: PNG file to write.
        t: (K,) time [s].
        beta: (K,) controller estimate of beta_e [Pa].
        true_beta: the plant's beta_e [Pa].
        beta_bounds: projection bounds of the estimate [Pa].
        torques, observer_torques: joint -> (K,) T_n estimates of the controller and the observer [N m].
        clamped: (K,) bool, some chamber at p_r or p_s.
        true_torque: the true lumped torque (None: not a single value).
    """
    plt = _pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 1, figsize=(8.0, 6.4), sharex=True, constrained_layout=True)
    colors = ('tab:blue', 'tab:orange', 'tab:green')
    for ax in axes:
        ax.fill_between(t, 0, 1, where=np.asarray(clamped, dtype=bool), color='0.88', step='mid',
                        transform=ax.get_xaxis_transform(), label='a chamber at a pressure clamp')
    ax = axes[0]
    ax.plot(t, np.asarray(beta) / 1e8, color='tab:red', lw=1.0, label=r'controller $\hat\beta_e$')
    ax.axhline(true_beta / 1e8, color='k', ls='--', lw=1.0, label=f'true {true_beta / 1e8:.4g}')
    for b in beta_bounds:
        ax.axhline(b / 1e8, color='0.4', ls=':', lw=0.8)
    ax.set_ylabel(r'$\beta_e$ [$10^8$ Pa] (bounds dotted)')
    ax.set_title(f'{title}\nbulk modulus')
    ax.legend(loc='upper right', fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[1]
    for k, (name, x) in enumerate(torques.items()):
        ax.plot(t, x, color=colors[k % 3], lw=1.0, label=f'controller $T_n$ {name}')
    for k, (name, x) in enumerate(observer_torques.items()):
        ax.plot(t, x, color=colors[k % 3], lw=1.0, ls='-.', label=f'observer $T_n$ {name}')
    if true_torque is not None:
        ax.axhline(true_torque, color='k', ls='--', lw=1.0, label=f'true {true_torque:g} N m')
    ax.set_ylabel('lumped torque estimate [N m]')
    ax.set_xlabel('time [s]')
    ax.set_title('lumped-disturbance estimates')
    ax.legend(loc='lower right', fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    ax.set_xlim(float(t[0]), float(t[-1]))
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return path

def plot_recovery(
    path: str | Path,
    panels: Sequence[tuple[str, Mapping[str, tuple[np.ndarray, np.ndarray]]]],
    *,
    eps: float,
    injections: Sequence[float] = (),
    ylim: float = 0.12,
    labels: Mapping[str, str] | None = None,
    clip_after: float | None = None,
) -> Path:
    """Tracking error of the evaluated follower for several controllers, one panel per scenario.

    Args:
        path: PNG file to write.
        panels: ``(title, {controller: (t [s], e)})`` per panel.
        eps: tolerance band half-width (drawn as ±eps).
        injections: disturbance injection instants [s] (dotted vertical lines).
        ylim: symmetric y-axis limit; larger errors are clipped (the title names who leaves the
            axis at or after ``clip_after``, default the first injection).
        labels: display names of the controllers.
    """
    plt = _pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    labels = dict(labels or {})
    fig, axes = plt.subplots(len(panels), 1, figsize=(10.0, 3.3 * len(panels) + 0.4), sharex=True,
                             constrained_layout=True, squeeze=False)
    cmap = plt.get_cmap('tab10')
    after = clip_after if clip_after is not None else (min(injections) if injections else None)
    for ax, (title, series) in zip(axes[:, 0], panels):
        clipped = []
        for k, (name, (t, e)) in enumerate(series.items()):
            e = np.asarray(e)
            sel = np.asarray(t) >= after if after is not None else slice(None)
            if np.size(e[sel]) and np.max(np.abs(e[sel])) > ylim:
                clipped.append(labels.get(name, name))
            ax.plot(t, e, color=cmap(k % 10), lw=0.9, label=labels.get(name, name))
        ax.axhspan(-eps, eps, color='0.85', zorder=0, label=f'band ±{eps:g}')
        for ti in injections:
            ax.axvline(ti, color='0.4', ls=':', lw=0.8)
        ax.set_ylim(-ylim, ylim)
        when = f' after t = {after:g} s' if after is not None else ''
        note = f'\noff-scale beyond ±{ylim:g}{when}: {", ".join(clipped)}' if clipped else ''
        ax.set_title(title + note, fontsize=10)
        ax.set_ylabel('error $x_1 - x_0$ [m, normalized]')
        ax.grid(alpha=0.3)
        ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    axes[-1, 0].set_xlabel('time [s] (dotted: disturbance steps)')
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------------------------
# Figures of one scored run (``hydrosync score --plot``)
# --------------------------------------------------------------------------------------------


def _figure(plt, rows: int, height: float = 2.4, width: float = 10.0):
    fig, axes = plt.subplots(rows, 1, figsize=(width, height * rows + 0.6), sharex=True, constrained_layout=True,
                             squeeze=False)
    return fig, axes[:, 0]


def _suptitle(fig, title: str) -> None:
    if title:
        fig.suptitle(title, fontsize=11)


def _save(plt, fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return path


def _finish(plt, fig, axes, title: str, span: tuple[float, float], path: str | Path) -> Path:
    """Title, shared time axis over ``span`` [s] on the last panel, and save."""
    _suptitle(fig, title)
    axes[-1].set_xlabel('time [s]')
    axes[-1].set_xlim(*span)
    return _save(plt, fig, path)


def _cols(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    return a[:, None] if a.ndim == 1 else a


def _legend(ax, **kw) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0, **kw)


def plot_positions(
    path: str | Path,
    t: np.ndarray,
    reference: np.ndarray,
    positions: Sequence[np.ndarray],
    joint_names: Sequence[str],
    *,
    unit: str = '',
    title: str = '',
) -> Path:
    """Positions of each follower (one panel each) against the leader's reference, per joint.

    Args:
        t: (K,) time [s]; reference: (K, n); positions: per follower (K, n).
    """
    plt = _pyplot()
    fig, axes = _figure(plt, len(positions))
    ref = _cols(reference)
    for i, (ax, x) in enumerate(zip(axes, positions)):
        x = _cols(x)
        for j, name in enumerate(joint_names):
            c = _COLORS[j % len(_COLORS)]
            ax.plot(t, x[:, j], color=c, lw=1.2, label=f'follower {i + 1} {name}')
            ax.plot(t, ref[:, j], color='k', ls='--', lw=0.8,
                    label=('reference $x_0$ (dashed)' if len(joint_names) == 1 else 'reference, each joint (dashed)')
                    if j == 0 else None)
        ax.set_ylabel(f'position [{unit}]' if unit else 'position')
        ax.set_title(f'follower {i + 1}', fontsize=10)
        ax.grid(alpha=0.3)
        _legend(ax)
    return _finish(plt, fig, axes, title, (float(t[0]), float(t[-1])), path)


def plot_errors(
    path: str | Path,
    t: np.ndarray,
    errors: Sequence[np.ndarray],
    *,
    eps: float,
    joint_names: Sequence[str] = (),
    injections: Sequence[float] = (),
    st1: Sequence[float] = (),
    st2: Sequence[Sequence[tuple[float, float]]] = (),
    unit: str = '',
    title: str = '',
) -> Path:
    """Tracking errors of each follower with the ``±eps`` band, the ST1 instant and the ST2 instants.

    A scalar error is drawn signed; a vector error as its norm ``|e|`` (what the band tests) with
    the joint errors thin. The y axis shows the error after the initial transient; larger values
    are clipped (the panel title says so).

    Args:
        errors: per follower (K,) or (K, n) errors.
        injections: disturbance instants [s] (dotted lines).
        st1: per follower ST1 [s] from ``t[0]`` (NaN: not settled; no line).
        st2: per follower ``(t_j, ST2_j)`` pairs; a triangle marks ``t_j + ST2_j``.
    """
    plt = _pyplot()
    fig, axes = _figure(plt, len(errors))
    t = np.asarray(t, dtype=float)
    t0, t_end = float(t[0]), float(t[-1])
    later = t >= t0 + 0.1 * (t_end - t0)
    for i, (ax, e) in enumerate(zip(axes, errors)):
        e = _cols(e)
        vector = e.shape[1] > 1
        shown = np.sqrt(np.sum(e * e, axis=1)) if vector else e[:, 0]
        if vector:
            for j in range(e.shape[1]):
                name = joint_names[j] if j < len(joint_names) else str(j)
                ax.plot(t, e[:, j], color=_COLORS[(j + 1) % len(_COLORS)], lw=0.6, alpha=0.7, label=f'$e$ {name}')
            ax.plot(t, shown, color='tab:blue', lw=1.1, label='$|e|$ (norm)')
        else:
            ax.plot(t, shown, color='tab:blue', lw=1.0, label=f'$e_{i + 1} = x_{i + 1} - x_0$')
        ax.axhspan(-eps, eps, color='0.85', zorder=0, label=f'band ±{eps:g}')
        tail = np.abs(e[later]) if np.any(later) else np.abs(e)
        lim = max(3.0 * eps, 1.15 * float(np.max(tail)) if tail.size else 0.0)
        peak = float(np.max(np.abs(e)))
        lim = min(lim, 1.1 * peak) if peak > 0 else eps * 3
        lim = max(lim, 2.0 * eps)
        ax.set_ylim(-lim, lim)
        for k, ti in enumerate(injections):
            ax.axvline(ti, color='0.35', ls=':', lw=0.9, label='disturbance injection' if k == 0 else None)
        s1 = st1[i] if i < len(st1) else math.nan
        if math.isfinite(s1):
            ax.axvline(t0 + s1, color='tab:green', ls='--', lw=1.0, label=f'ST1 = {s1:.3f} s')
        pairs = list(st2[i]) if i < len(st2) else []
        marks = [(tj + v, v) for tj, v in pairs if math.isfinite(v)]
        if marks:
            ax.plot([m[0] for m in marks], [-0.88 * lim] * len(marks), ls='none', marker='^', color='tab:red',
                    ms=7, label='settled again ($t_j$ + ST2$_j$)')
            for x_m, v in marks:
                ax.annotate(f'ST2 {v:.2f} s', (x_m, -0.88 * lim), xytext=(4, 3), textcoords='offset points',
                            fontsize=7, color='tab:red')
        for tj, v in pairs:
            if not math.isfinite(v) and t0 <= tj <= t_end:
                ax.annotate('ST2 NaN', (tj, -0.88 * lim), xytext=(4, 3), textcoords='offset points', fontsize=7,
                            color='0.3')
        st1_text = f'ST1 = {s1:.3f} s' if math.isfinite(s1) else 'ST1 = NaN (not settled before t_d)'
        clipped = ', initial transient clipped' if peak > lim else ''
        ax.set_title(f'follower {i + 1}: {st1_text}{clipped}', fontsize=10)
        ax.set_ylabel(f'error [{unit}]' if unit else 'error')
        ax.grid(alpha=0.3)
        _legend(ax)
    return _finish(plt, fig, axes, title, (t0, t_end), path)


def plot_inputs(
    path: str | Path,
    t: np.ndarray,
    commands: Sequence[np.ndarray],
    applied: Sequence[np.ndarray],
    *,
    channel_names: Sequence[str] = (),
    saturation: float | None = None,
    label: str = 'input',
    title: str = '',
) -> Path:
    """Controller command (thin, light) and applied input (solid) per channel, one panel per follower."""
    plt = _pyplot()
    fig, axes = _figure(plt, len(commands))
    for i, (ax, c, a) in enumerate(zip(axes, commands, applied)):
        c, a = _cols(c), _cols(a)
        for j in range(c.shape[1]):
            name = channel_names[j] if j < len(channel_names) else f'u{j + 1}'
            col = _COLORS[j % len(_COLORS)]
            ax.plot(t, c[:, j], color=col, ls='--', lw=0.8, alpha=0.55, label=f'command {name} (dashed)')
            ax.plot(t, a[:, j], color=col, lw=1.0, label=f'applied {name}')
        if saturation is not None and math.isfinite(saturation):
            for sgn in (1, -1):
                ax.axhline(sgn * saturation, color='k', ls=':', lw=1.1,
                           label=f'saturation ±{saturation:g}' if sgn == 1 else None)
        ax.set_ylabel(label)
        ax.set_title(f'follower {i + 1}', fontsize=10)
        ax.grid(alpha=0.3)
        _legend(ax)
    return _finish(plt, fig, axes, title, (float(t[0]), float(t[-1])), path)


def _diagnostic_groups(names: Sequence[str], joints: Sequence[str]) -> dict[str, list[tuple[int, str]]]:
    """Group ``prefix/<joint>`` columns under ``prefix``; other columns stand alone."""
    groups: dict[str, list[tuple[int, str]]] = {}
    for k, name in enumerate(names):
        head, _, leaf = name.rpartition('/')
        key, member = (head, leaf) if head and leaf in joints else (name, '')
        groups.setdefault(key, []).append((k, member))
    return groups


def plot_diagnostics(
    path: str | Path,
    t: np.ndarray,
    names: Sequence[Sequence[str]],
    diagnostics: Sequence[np.ndarray],
    joint_names: Sequence[str],
    *,
    title: str = '',
) -> Path | None:
    """Controller diagnostics (sliding variables, adaptive gains, estimates), one panel per quantity.

    Columns ``name/<joint>`` share a panel; followers are colours, joints line styles. Returns
    None (no file) when no follower has diagnostics.
    """
    order: dict[str, None] = {}
    per_follower = []
    for n, d in zip(names, diagnostics):
        g = _diagnostic_groups(n, joint_names) if np.size(d) else {}
        per_follower.append(g)
        order.update(dict.fromkeys(g))
    if not order:
        return None
    plt = _pyplot()
    fig, axes = _figure(plt, len(order), height=1.9)
    for ax, key in zip(axes, order):
        for i, (g, d) in enumerate(zip(per_follower, diagnostics)):
            for m, (k, member) in enumerate(g.get(key, [])):
                lab = f'follower {i + 1}' + (f' {member}' if member else '')
                # one follower: a colour per joint; several: a colour per follower, a style per joint
                color = _COLORS[(m if len(diagnostics) == 1 else i) % len(_COLORS)]
                style = '-' if len(diagnostics) == 1 else _STYLES[m % len(_STYLES)]
                ax.plot(t, np.asarray(d)[:, k], color=color, ls=style, lw=0.9, label=lab)
        ax.set_title(key, fontsize=9, loc='left')
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis='y', style='sci', scilimits=(-3, 4), useOffset=False)
        _legend(ax)
    return _finish(plt, fig, axes, title, (float(t[0]), float(t[-1])), path)


def plot_pressures(
    path: str | Path,
    t: np.ndarray,
    names: Sequence[Sequence[str]],
    pressures: Sequence[np.ndarray],
    *,
    p_supply: float | None = None,
    p_tank: float | None = None,
    title: str = '',
) -> Path:
    """Chamber pressures [MPa] per follower with the supply and tank pressures."""
    plt = _pyplot()
    fig, axes = _figure(plt, len(pressures), height=2.8)
    for i, (ax, n, p) in enumerate(zip(axes, names, pressures)):
        p = _cols(p) / 1e6
        for k, name in enumerate(n):
            chamber = name.split('/')[0].upper()
            ax.plot(t, p[:, k], color=_COLORS[k % len(_COLORS)], ls='-' if chamber == 'P1' else '--', lw=1.0,
                    label=name)
        if p_supply is not None:
            ax.axhline(p_supply / 1e6, color='k', ls='-', lw=0.8, label=f'supply $P_s$ = {p_supply / 1e6:g} MPa')
        if p_tank is not None:
            ax.axhline(p_tank / 1e6, color='0.4', ls='-', lw=0.8, label=f'tank $P_r$ = {p_tank / 1e6:g} MPa')
        ax.set_ylabel('pressure [MPa]')
        ax.set_title(f'follower {i + 1} chamber pressures', fontsize=10)
        ax.grid(alpha=0.3)
        _legend(ax, ncol=1)
    return _finish(plt, fig, axes, title, (float(t[0]), float(t[-1])), path)


def plot_error_overlay(
    path: str | Path,
    series: Mapping[str, tuple[np.ndarray, np.ndarray]],
    *,
    eps: float,
    injections: Sequence[float] = (),
    unit: str = '',
    title: str = 'follower 1 tracking error of every run',
) -> Path:
    """Follower-1 error of several runs on one axis (vector errors as their norm), with the band."""
    plt = _pyplot()
    fig, axes = _figure(plt, 1, height=4.0)
    ax = axes[0]
    tail_max, peak, t_lo, t_hi = 0.0, 0.0, math.inf, -math.inf
    for k, (label, (t, e)) in enumerate(series.items()):
        t, e = np.asarray(t, dtype=float), _cols(e)
        shown = np.sqrt(np.sum(e * e, axis=1)) if e.shape[1] > 1 else e[:, 0]
        ax.plot(t, shown, color=plt.get_cmap('tab10')(k % 10), lw=0.9, label=label)
        later = t >= t[0] + 0.1 * (t[-1] - t[0])
        tail_max = max(tail_max, float(np.max(np.abs(shown[later]))) if np.any(later) else 0.0)
        peak = max(peak, float(np.max(np.abs(shown))))
        t_lo, t_hi = min(t_lo, float(t[0])), max(t_hi, float(t[-1]))
    ax.axhspan(-eps, eps, color='0.85', zorder=0, label=f'band ±{eps:g}')
    for k, ti in enumerate(injections):
        ax.axvline(ti, color='0.35', ls=':', lw=0.9, label='disturbance injection' if k == 0 else None)
    lim = max(3.0 * eps, 1.15 * tail_max)
    ax.set_ylim(-lim, lim)
    ax.set_title(title + (' (initial transient clipped)' if peak > lim else ''), fontsize=10)
    ax.set_ylabel(f'error $e_1$ [{unit}]' if unit else 'error $e_1$ [unit of each run]')
    ax.set_xlabel('time [s]')
    ax.set_xlim(t_lo, t_hi)
    ax.grid(alpha=0.3)
    _legend(ax)
    return _save(plt, fig, path)


def _stem(name: str) -> str:
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', name).strip('_') or 'run'


def plot_run(out_dir: str | Path, stem: str, trace: RunTrace, score: RunScore,
             plant_kind: str | None = None) -> list[Path]:
    """Every figure of one scored run: ``<stem>_positions``, ``_errors``, ``_inputs``, ``_diagnostics``
    (if the controller has diagnostics) and ``_pressures`` (if the plant records chamber pressures)."""
    from ...core.metrics import chamber_pressure_columns
    from .score import plant_pressures, plant_units

    out = Path(out_dir)
    stem = _stem(stem)
    unit, input_label = plant_units(plant_kind)
    fs = trace.followers
    joints = fs[0].joint_names
    title = f'{score.scenario} / {score.controller}, seed {score.seed}'
    t = trace.t
    errors = [f.position - trace.reference for f in fs]
    paths = [plot_positions(out / f'{stem}_positions.png', t, trace.reference, [f.position for f in fs], joints,
                            unit=unit, title=title)]
    st1, st2 = [], []
    for i in range(1, len(fs) + 1):
        s = score.followers.get(i)
        st1.append(s.st1 if s else math.nan)
        if s is None:
            st2.append(())
        elif s.injection_times:
            st2.append(tuple(zip(s.injection_times, s.st2_per_injection)))
        else:
            st2.append(((s.t_d, s.st2),))
    injections = next((s.injection_times for s in score.followers.values()), ())
    settings = score.settings
    paths.append(plot_errors(out / f'{stem}_errors.png', t, errors, eps=settings.eps, joint_names=joints,
                             injections=injections, st1=st1, st2=st2, unit=unit,
                             title=f'{title}: tracking errors (eps = {settings.eps:g}, T_w = {settings.t_w:g} s)'))
    details = next(iter(score.details.values()), None)
    paths.append(plot_inputs(out / f'{stem}_inputs.png', t, [f.command for f in fs], [f.applied_input for f in fs],
                             channel_names=joints if fs[0].command.shape[1] == len(joints) else (),
                             saturation=details.saturation_limit if details else None, label=input_label,
                             title=f'{title}: control inputs'))
    diag = plot_diagnostics(out / f'{stem}_diagnostics.png', t, [f.diagnostic_names for f in fs],
                            [f.diagnostics for f in fs], joints, title=f'{title}: controller diagnostics')
    if diag is not None:
        paths.append(diag)
    pressures = plant_pressures(plant_kind)
    cols = [chamber_pressure_columns(f.internal_names, pressures) if f.internals.size else () for f in fs]
    if any(cols):
        have = [i for i, c in enumerate(cols) if c]
        stats = next((d.pressure for d in score.details.values() if d.pressure is not None), None)
        paths.append(plot_pressures(
            out / f'{stem}_pressures.png', t, [[fs[i].internal_names[k] for k in cols[i]] for i in have],
            [fs[i].internals[:, list(cols[i])] for i in have],
            p_supply=stats.p_supply if stats else None, p_tank=stats.p_tank if stats else None,
            title=f'{title}: chamber pressures'))
    return paths
