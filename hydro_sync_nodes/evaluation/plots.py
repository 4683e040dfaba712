"""Figures of the comparison report (matplotlib, Agg backend: headless, PNG files).

Every function takes plain arrays, writes one PNG and returns its path; matplotlib is imported
lazily so that the rest of the evaluation package does not need it.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

__all__ = ['plot_arc', 'plot_recovery']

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
