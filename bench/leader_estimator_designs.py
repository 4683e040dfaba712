"""Distributed leader estimators side by side, estimators alone (no plants, no laws).

Usage::

    .venv/bin/python bench/leader_estimator_designs.py [--graphs chain3,ring10,...]

Every follower keeps an estimate (p, v) of the leader's position and velocity and shares it;
each design updates synchronously from the neighbours' estimates and the leader's sample of the
previous step (``previous_step``), explicit Euler, dt = 1 ms, leader ``sin t``, 12 s, estimates
starting at the follower's initial position and zero velocity (the sampled consensus, as
``core/leader_estimator.py``, does not use an estimate that rests on no leader sample yet). Printed per design and graph:
the largest position, velocity and acceleration error after 4 s, the acceleration estimate's
total variation per second after 4 s (the leader's is 0.59) and the time after which the position
error stays below 1e-3. ``docs/conventions.md`` ("Leader estimation") quotes these figures.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hydro_sync_nodes.core.graph import Topology, preset  # noqa: E402
from hydro_sync_nodes.evaluation.campaigns.topology_study import random_graph  # noqa: E402

DT, T_END, T_SS = 1e-3, 12.0, 4.0
A_BOUND = J_BOUND = 1.0  # sin t


def graphs() -> dict[str, Topology]:
    out = {f'{k}{n}': preset(k, n, pinned='hub' if k == 'star' else 'first')
           for k in ('chain', 'ring', 'star') for n in (3, 10, 20)}
    b = np.zeros(10)
    b[0] = 1.0
    out['random10'] = Topology(random_graph(10), b)  # the topology study's
    return out


def sig(x, e):
    return np.sign(x) * np.abs(x) ** e


# Each design: state (p, v, a, aux) and consensus errors sp, sv (normalized by the in-degree).
def crm(p, v, a, aux, sp, sv):
    """Cao, Ren & Meng (2010): v' = -beta sgn(sv), p' = v - alpha sgn(sp); a = 2nd-order low-pass of dv/dt."""
    beta, alpha, g = 1.5 * A_BOUND, 0.5, DT / (0.02 + DT)
    v2 = v - DT * beta * np.sign(sv)
    p2 = p + DT * (v - alpha * np.sign(sp))
    f = aux + g * ((v2 - v) / DT - aux)
    return p2, v2, a + g * (f - a), f


def dred(p, v, a, aux, sp, sv):
    """Distributed robust exact differentiator (Levant 3rd order on the position consensus), L = 2 J."""
    L = 2.0 * J_BOUND
    c = np.cbrt(np.abs(sp))
    s = np.sign(sp)
    return (p + DT * (v - 2.0 * L ** (1 / 3) * c * c * s), v + DT * (a - 3.0 * L ** (2 / 3) * c * s),
            a - DT * 1.1 * L * s, aux)


def dred_pv(p, v, a, aux, sp, sv):
    """Super-twisting differentiator on the shared velocities, continuous position consensus."""
    L = 2.0 * J_BOUND
    p2 = p + DT * (v - 100.0 * sp - 5.0 * sig(sp, 0.5))
    v2 = v + DT * (a - 1.5 * math.sqrt(L) * sig(sv, 0.5))
    return p2, v2, a - DT * 1.1 * L * np.sign(sv), aux


def cft_pv(p, v, a, aux, sp, sv, w=40.0, al=0.8):
    """Continuous finite-time (fractional powers) cascade: velocity differentiator, position consensus."""
    return (p + DT * (v - w * sig(sp, al)), v + DT * (a - 2 * w * sig(sv, al)), a - DT * w * w * sig(sv, 2 * al - 1), aux)


def lin_pv(p, v, a, aux, sp, sv, w=200.0):
    """Linear cascade: 2nd-order observer on the shared velocities, 1st-order position consensus."""
    return p + DT * (v - w * sp), v + DT * (a - 2 * w * sv), a - DT * w * w * sv, aux


LITERATURE = {'CRM sliding mode': crm, 'DRED (3rd order, p)': dred, 'DRED (p, v)': dred_pv,
              'continuous finite-time': cft_pv, 'linear cascade': lin_pv}


def run(topo: Topology, design: str, x0, v0, a0):
    A, b, n = topo.adjacency, topo.pinning, topo.n
    K = len(x0)
    init = 0.1 * np.cos(2 * np.pi * np.arange(n) / n)
    p, v, a, aux = init.copy(), np.zeros(n), np.zeros(n), np.zeros(n)
    if design == 'sampled consensus':  # core/leader_estimator.py with ideal links, vectorized
        wb = 10.0 * b
        c = DT / (0.005 + DT)
        informed = np.zeros(n, dtype=bool)
    else:
        deg = A.sum(1) + b
        step = LITERATURE[design]
    ep, ev, ea = np.zeros(K), np.zeros(K), np.zeros(K)
    tva = 0.0
    s0 = int(T_SS / DT)
    with np.errstate(all='ignore'):
        for k in range(1, K):
            if design == 'sampled consensus':
                # an estimate that rests on no leader sample yet (the start) is not used by the neighbours
                h = DT
                Wk = A * informed[None, :]
                tot = Wk.sum(1) + wb
                use = tot > 0
                Wn = np.divide(Wk, tot[:, None], out=np.zeros_like(Wk), where=use[:, None])
                wln = np.divide(wb, tot, out=np.zeros_like(wb), where=use)
                own_p, own_v = p + v * h + a * h * h / 2, v + a * h
                p2 = np.where(use, Wn @ (p + v * h) + a * h * h / 2 * Wn.sum(1)
                              + wln * (x0[k - 1] + v0[k - 1] * h + a0[k - 1] * h * h / 2), own_p)
                v2 = np.where(use, Wn @ v + a * h * Wn.sum(1) + wln * (v0[k - 1] + a0[k - 1] * h), own_v)
                first = use & ~informed
                a2 = np.where(first, np.where(wb > 0, a0[k - 1], 0.0), a + c * ((v2 - v) / h - a))
                informed = informed | use
            else:
                sp = (deg * p - A @ p - b * x0[k - 1]) / deg
                sv = (deg * v - A @ v - b * v0[k - 1]) / deg
                p2, v2, a2, aux = step(p, v, a, aux, sp, sv)
            if k >= s0:
                tva += float(np.max(np.abs(a2 - a)))
            p, v, a = p2, v2, a2
            if not np.all(np.isfinite(p)) or np.max(np.abs(p)) > 1e3:
                return None
            ep[k], ev[k], ea[k] = np.max(np.abs(p - x0[k])), np.max(np.abs(v - v0[k])), np.max(np.abs(a - a0[k]))
    above = np.flatnonzero(ep > 1e-3)
    settle = (above[-1] + 1) * DT if len(above) and above[-1] < K - 1 else math.nan
    return ep[s0:].max(), ev[s0:].max(), ea[s0:].max(), tva / (T_END - T_SS), settle


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--graphs', default='', help='comma-separated subset (default: all)')
    args = ap.parse_args()
    t = np.arange(int(round(T_END / DT))) * DT
    x0, v0, a0 = np.sin(t), np.cos(t), -np.sin(t)
    chosen = graphs()
    if args.graphs:
        chosen = {k: chosen[k] for k in args.graphs.split(',')}
    print(f'{"design":24s} {"graph":9s} {"|p err|":>9s} {"|v err|":>9s} {"|a err|":>9s} {"TV(a)/s":>9s} {"<1e-3 from":>10s}')
    for design in ('sampled consensus', *LITERATURE):
        for name, topo in chosen.items():
            r = run(topo, design, x0, v0, a0)
            cells = 'diverged' if r is None else ' '.join(f'{x:9.2e}' for x in r[:4]) + f' {r[4]:9.2f}s'
            print(f'{design:24s} {name:9s} {cells}', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
