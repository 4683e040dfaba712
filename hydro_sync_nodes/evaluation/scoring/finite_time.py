"""Checking the finite-time reaching claim of spec 3.4 on a recorded run (position-stage FTSMC).

The claim: with ``V = s^2 / 2`` and ``s' = -K1 sw(s) - K2 s + Delta``, ``|Delta| <= Delta_bar``, the
sliding variable reaches the boundary layer ``|s| <= phi`` within

    T <= ln(1 + kappa2 |s(0)| / kappa1) / kappa2,   kappa1 = K1_0 tanh(1) - Delta_bar,  kappa2 = K2

(``tanh(1)``: outside the layer ``tanh(|s|/phi) >= tanh(1)``; 1 for ``sat`` and ``sign``;
``K1_hat >= K1_0`` throughout). For follower ``i`` of the consensus law,

    Delta = sum_j a_ij (a_hat_j - x_j'') + d_i (x_i'' - a_cmd_i),

the neighbours' accelerations the law did not know (``a_hat_j`` is the leader's ``x_0''`` for a
pinned follower with ``accel_source: leader``, else its own estimate, replayed here from the
velocities it received) and everything by which its own acceleration differed from the command
(disturbance, model error, saturation). Both are measured over the reaching interval from the
recorded true velocities, so the bound is checked a posteriori on what actually acted.
``s(0)`` is ``s`` at the first step with every neighbour's and (if pinned) the leader's data (the
``finite_time`` metadata entry), and ``reaching_time`` the time from there until ``|s|`` enters
the layer and stays in it until ``t_d``. ``kappa1 <= 0`` gives an infinite bound: the claim does
not apply (the residual exceeds the switching gain); the bound without residual (the derivation as
stated, ``Delta_bar = 0``) is reported beside it, and a measured time above it is shown as its
violation.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...core.neighbours import NeighbourAcceleration
from ...core.plants import plant_class
from .trace import RunTrace

__all__ = ['ReachingCheck', 'entry_index', 'reaching_bound', 'reaching_checks']


@dataclass(frozen=True)
class ReachingCheck:
    """One follower's reaching time against its bound [s]; ``violated`` when the time exceeds the
    bound by more than one control period."""

    reaching_time: float
    reaching_bound: float
    reaching_bound_nominal: float
    reaching_residual: float
    s0: float
    t0: float

    @property
    def violated(self) -> bool:
        """The measured time exceeds the bound for the residual that acted."""
        return math.isfinite(self.reaching_time) and self.reaching_time > self.reaching_bound

    @property
    def nominal_violated(self) -> bool:
        """The measured time exceeds the bound without residual (the paper's derivation as stated)."""
        return math.isfinite(self.reaching_time) and self.reaching_time > self.reaching_bound_nominal

    def to_dict(self) -> dict[str, Any]:
        def j(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None
        return {'reaching_time': j(self.reaching_time), 'reaching_bound': j(self.reaching_bound),
                'reaching_bound_nominal': j(self.reaching_bound_nominal),
                'reaching_residual': j(self.reaching_residual), 'reaching_s0': j(self.s0),
                'reaching_t0': j(self.t0), 'reaching_violated': bool(self.violated),
                'reaching_nominal_violated': bool(self.nominal_violated)}


def entry_index(s: np.ndarray, phi: float, k0: int, kd: int) -> int:
    """The first step in ``k0 .. kd - 1`` from which ``|s| <= phi`` holds up to ``kd - 1``; ``kd`` if none."""
    outside = np.flatnonzero(np.abs(s[k0:kd]) > phi)
    return k0 if outside.size == 0 else k0 + int(outside[-1]) + 1


def reaching_bound(s0: float, kappa1: float, kappa2: float) -> float:
    """``ln(1 + kappa2 |s0| / kappa1) / kappa2`` (``|s0| / kappa1`` for ``kappa2 = 0``); inf for ``kappa1 <= 0``."""
    return _bound(s0, kappa1, kappa2)


def _bound(s0: float, kappa1: float, kappa2: float) -> float:
    if not kappa1 > 0.0:
        return math.inf
    if s0 == 0.0:
        return 0.0
    return abs(s0) / kappa1 if kappa2 <= 0.0 else math.log1p(kappa2 * abs(s0) / kappa1) / kappa2


def reaching_checks(trace: RunTrace, cfg: dict[str, Any] | None, t_d: float) -> dict[int, ReachingCheck]:
    """The check of every follower of a position-stage FTSMC run (empty for other laws or without the data)."""
    from ...engine.scenario import scenario_from_dict

    record = trace.metadata.get('finite_time')
    if not cfg or not record or (cfg.get('controller') or {}).get('name') != 'ftsmc':
        return {}
    try:
        sc = scenario_from_dict(cfg, trace.source)
    except Exception:  # noqa: BLE001 - a config that no longer loads: nothing to check
        return {}
    if plant_class(sc.plant.kind).stage != 'position' or trace.reference_acceleration.size == 0:
        return {}
    rows = json.loads(record).get('per_follower', [])
    p = sc.controller.params
    k1 = p.K1_0 * (math.tanh(1.0) if p.switch == 'tanh' else 1.0)
    t, dt = trace.t, sc.dt
    K = t.size
    acc = [np.diff(f.velocity[:, 0], append=np.nan) / dt for f in trace.followers]  # x'' over step k
    a0 = trace.reference_acceleration[:, 0]
    out = {}
    for i, f in enumerate(trace.followers):
        row = rows[i] if i < len(rows) else {}
        t0 = row.get('t0')
        if t0 is None or not any(n.startswith('s/') for n in f.diagnostic_names):
            continue
        col = next(c for c, n in enumerate(f.diagnostic_names) if n.startswith('s/'))
        s = f.diagnostics[:, col]
        k0 = int(np.searchsorted(t, t0 - 0.5 * dt))
        kd = int(np.searchsorted(t, t_d - 0.5 * dt))
        if not k0 < kd <= K:
            continue
        k_reach = entry_index(s, p.phi, k0, kd)
        reaching_time = float(t[k_reach] - t[k0]) if k_reach < kd else math.nan
        end = k_reach if k_reach < kd else kd
        residual = _residual(sc, i, f, trace, acc, a0, k0, max(end, k0 + 1))
        nominal = _bound(float(s[k0]), k1, p.K2)
        out[i + 1] = ReachingCheck(reaching_time, _bound(float(s[k0]), k1 - residual, p.K2), nominal, residual,
                                   float(s[k0]), float(t[k0]))
    return out


def _residual(sc: Any, i: int, f: Any, trace: RunTrace, acc: list[np.ndarray], a0: np.ndarray, k0: int,
              k1: int) -> float:
    """``max |Delta|`` over steps ``k0 .. k1 - 1`` (module docstring)."""
    local = sc.local_graph(i)
    model = sc.nominal_plant(i).position_model()
    pinned = local.pinned
    use_leader = pinned and getattr(sc.controller.params, 'accel_source', 'leader') == 'leader'
    v_meas = f.measured_velocity
    # a_cmd from the command through the nominal model, as the law computed it
    a_cmd = (model.gain * f.command[:, 0] - model.damping * (v_meas[:, 0] if v_meas.size else f.velocity[:, 0])) \
        / model.mass
    steps = range(k0, k1)
    delta = np.zeros(len(steps))
    degree = np.full(len(steps), float(local.pinning))
    estimator = None
    if not use_leader and local.neighbour_weights:
        estimator = NeighbourAcceleration(sc.neighbour_acceleration, sc.dt, tuple(local.neighbour_weights), 1)
    for j, a_ij in local.neighbour_weights.items():
        schedule = sc.link_schedule(i, j)
        vj = trace.followers[j].measured_velocity
        if not use_leader and not vj.size:
            return math.nan
        for k in range(k1):  # the estimate is replayed from the first step, as the follower computed it
            src = schedule.source(k)
            if src is None:
                continue
            a_hat = a0[k] if use_leader else float(estimator.update(j, src, np.array([vj[src, 0]]))[0])
            if k >= k0:
                n = k - k0
                degree[n] += a_ij
                delta[n] += a_ij * (a_hat - acc[j][k])
    own = np.array([acc[i][k] - a_cmd[k] for k in steps])
    delta += degree * own
    finite = delta[np.isfinite(delta)]
    return float(np.abs(finite).max()) if finite.size else math.nan
