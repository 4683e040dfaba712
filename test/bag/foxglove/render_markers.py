"""Draw ``/viz/arms`` markers as Foxglove decoded them (the JSON of ``decode_bag.mjs``), to look at the geometry.

    python render_markers.py OUT.png TITLE=DECODED.json[@K,K,...] ...

Each panel is one decoded bag at the marker messages K (default: the first and the last), drawn in
3D with matplotlib: cylinders as wire cylinders, cubes as boxes, line strips as lines, sphere lists
as dots, labels as text; later frames fainter-to-stronger so the motion shows.
"""
from __future__ import annotations

import json
import math
import sys

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

CUBE, CYLINDER, LINE_STRIP, SPHERE_LIST, TEXT = 1, 3, 4, 7, 9


def _xyz(p: dict) -> tuple[float, float, float]:
    return p['x'], p['y'], p['z']


def draw(ax, marker: dict, alpha: float) -> None:
    x, y, z = _xyz(marker['pose']['position'])
    sx, sy, sz = _xyz(marker['scale'])
    c = marker['color']
    color = (c['r'], c['g'], c['b'])
    a = alpha * max(c['a'], 0.3)
    kind = marker['type']
    if kind == CYLINDER:
        ring = [2 * math.pi * k / 24 for k in range(25)]
        for h in (z - sz / 2, z + sz / 2):
            ax.plot([x + sx / 2 * math.cos(t) for t in ring], [y + sy / 2 * math.sin(t) for t in ring], [h] * 25,
                    color=color, alpha=a, lw=1)
        for t in ring[::4]:
            px, py = x + sx / 2 * math.cos(t), y + sy / 2 * math.sin(t)
            ax.plot([px, px], [py, py], [z - sz / 2, z + sz / 2], color=color, alpha=a, lw=1)
    elif kind == CUBE:
        xs, ys, zs = (x - sx / 2, x + sx / 2), (y - sy / 2, y + sy / 2), (z - sz / 2, z + sz / 2)
        for i in xs:
            for j in ys:
                ax.plot([i, i], [j, j], zs, color=color, alpha=a)
        for i in xs:
            for k in zs:
                ax.plot([i, i], ys, [k, k], color=color, alpha=a)
        for j in ys:
            for k in zs:
                ax.plot(xs, [j, j], [k, k], color=color, alpha=a)
    elif kind == LINE_STRIP:
        pts = [_xyz(p) for p in marker['points']]
        ax.plot(*zip(*pts), color=color, alpha=a, lw=3)
    elif kind == SPHERE_LIST:
        pts = [_xyz(p) for p in marker['points']]
        ax.scatter(*zip(*pts), color=color, alpha=a, s=25)
    elif kind == TEXT and alpha == 1.0:
        ax.text(x, y, z, marker['text'], fontsize=8)


def main(argv: list[str]) -> None:
    out, panels = argv[0], argv[1:]
    fig = plt.figure(figsize=(5.2 * len(panels), 5.0))
    for n, spec in enumerate(panels):
        title, _, rest = spec.partition('=')
        path, _, frames = rest.partition('@')
        with open(path) as fh:
            decoded = json.load(fh)
        msgs = decoded['messages']['/viz/arms']
        picks = [int(k) for k in frames.split(',')] if frames else [0, len(msgs) - 1]
        ax = fig.add_subplot(1, len(panels), n + 1, projection='3d')
        for rank, k in enumerate(picks):
            alpha = 0.35 + 0.65 * (rank + 1) / len(picks)
            for marker in msgs[k]['message']['markers']:
                draw(ax, marker, 1.0 if rank == len(picks) - 1 else alpha)
        times = ', '.join(f'{msgs[k]["logTime"] / 1e9:.2f}' for k in picks)
        ax.set_title(f'{title}\nt = {times} s (last solid)', fontsize=9)
        ax.set_xlabel('x [m]')
        ax.set_ylabel('y [m]')
        ax.set_zlabel('z [m]')
        lims = [ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()]
        span = max(hi - lo for lo, hi in lims) / 2
        for setter, (lo, hi) in zip((ax.set_xlim3d, ax.set_ylim3d, ax.set_zlim3d), lims):
            mid = (lo + hi) / 2
            setter(mid - span, mid + span)
    fig.tight_layout()
    fig.savefig(out, dpi=90)


if __name__ == '__main__':
    main(sys.argv[1:])
