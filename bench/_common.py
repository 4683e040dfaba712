"""Pieces the benchmark scripts share: machine facts, scenario variants, distributed runs with CPU sampling.

Nothing here asserts a timing; the scripts print figures and return them as plain dicts
(JSON-ready), and :mod:`report` turns them into ``docs/performance.md``.
"""
from __future__ import annotations

import copy
import datetime as _dt
import json
import os
import platform
import shutil
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / 'config' / 'scenarios'
S0 = SCENARIOS / 's0_step_disturbances.yaml'

_CLK_TCK = os.sysconf('SC_CLK_TCK') if hasattr(os, 'sysconf') else 100


# --------------------------------------------------------------------------- machine facts

def read_cpu_times() -> list[int] | None:
    """The aggregate ``cpu`` line of ``/proc/stat`` (user nice system idle iowait irq softirq steal ...)."""
    try:
        with open('/proc/stat') as f:
            for line in f:
                if line.startswith('cpu '):
                    return [int(x) for x in line.split()[1:]]
    except OSError:
        return None
    return None


def cpu_shares(before: list[int] | None, after: list[int] | None) -> dict[str, float | None]:
    """Busy, idle and steal shares of all CPUs between two :func:`read_cpu_times` samples."""
    if not before or not after:
        return {'busy': None, 'idle': None, 'steal': None}
    d = [b - a for a, b in zip(before, after)]
    total = sum(d[:8])  # guest time is counted in user already
    if total <= 0:
        return {'busy': None, 'idle': None, 'steal': None}
    idle = d[3] + (d[4] if len(d) > 4 else 0)
    steal = d[7] if len(d) > 7 else 0
    return {'busy': round((total - idle - steal) / total, 4), 'idle': round(idle / total, 4),
            'steal': round(steal / total, 4)}


def load_average() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except (AttributeError, OSError):
        return None


def versions() -> dict[str, str]:
    from importlib import metadata

    out = {'python': platform.python_version()}
    for pkg in ('hydro_sync_nodes', 'numpy', 'rosbags', 'mcap', 'mcap-ros2-support', 'zstandard',
                'ros-jazzy-rclpy', 'ros-jazzy-rmw-fastrtps-cpp', 'PyYAML'):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = 'not installed'
    return out


def machine() -> dict[str, Any]:
    model = ''
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return {'cpu_count': os.cpu_count(), 'cpu_model': model, 'platform': platform.platform(),
            'machine': platform.machine()}


def now_iso() -> str:
    return _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()


@contextmanager
def measured_phase() -> Iterator[dict[str, Any]]:
    """Wall time, load average and CPU shares (steal included) of the enclosed block, into the yielded dict."""
    info: dict[str, Any] = {'load_before': load_average()}
    cpu0, t0 = read_cpu_times(), time.monotonic()
    try:
        yield info
    finally:
        info['wall_s'] = round(time.monotonic() - t0, 2)
        info['cpu'] = cpu_shares(cpu0, read_cpu_times())
        info['load_after'] = load_average()


# --------------------------------------------------------------------------- scenarios

def scenario_data(file: str | Path = S0, **changes: Any) -> dict[str, Any]:
    """Scenario mapping of ``file`` (bases merged) with keys replaced (``a__b`` for nested ``a.b``)."""
    from hydro_sync_nodes.engine.scenario import _load_with_bases

    data = copy.deepcopy(_load_with_bases(Path(file) if Path(file).is_absolute() else SCENARIOS / file))
    for key, value in changes.items():
        parts = key.split('__')
        target = data
        for p in parts[:-1]:
            target = target.setdefault(p, {})
        target[parts[-1]] = value
    return data


def scenario(file: str | Path = S0, **changes: Any):
    from hydro_sync_nodes.engine.scenario import scenario_from_dict

    return scenario_from_dict(scenario_data(file, **changes), f'{Path(file).name} (bench variant)')


def scaled_scenario(n: int, topology: str, duration: float, **changes: Any):
    """S0 with ``n`` followers on a preset topology (``chain``: follower 1 pinned; ``all_to_all``: all pinned)."""
    base = [0.20, -0.15, 0.10]
    pos = [base[i % 3] for i in range(n)]
    return scenario(S0, duration=duration,
                    topology={'preset': topology, 'n': n, 'pinned': 'first' if topology == 'chain' else 'all'},
                    plant__initial_positions=pos, plant__initial_velocities=[0.0] * n, **changes)


# --------------------------------------------------------------------------- process CPU

def proc_cpu_seconds(pid: int) -> float | None:
    """utime + stime of a live process from ``/proc/<pid>/stat`` [s]; None once it is gone."""
    try:
        text = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return None
    fields = text[text.rfind(')') + 2:].split()
    return (int(fields[11]) + int(fields[12])) / _CLK_TCK  # fields 14 and 15 of stat(5)


class CpuSampler:
    """Samples the CPU time of a run's node processes every ``period`` s until stopped.

    ``status_file`` (the plant's ``status.json``) marks the run phase: CPU seconds between the
    plant reporting ``running`` and reporting an end state are kept apart from start-up.
    """

    def __init__(self, period: float = 0.1) -> None:
        self.period = period
        self.procs: dict[str, int] = {}
        self.last: dict[str, float] = {}
        self.at_run_start: dict[str, float] = {}
        self.at_run_end: dict[str, float] = {}
        self.status_file: Path | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def attach(self, group: Any, status_file: Path | None) -> None:
        self.procs = {p.name: p.popen.pid for p in group.procs}
        self.status_file = status_file
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _state(self) -> str:
        if self.status_file is None:
            return ''
        try:
            return str(json.loads(self.status_file.read_text()).get('state', ''))
        except (OSError, ValueError):
            return ''

    def _loop(self) -> None:
        while not self._stop.is_set():
            state = self._state()
            for name, pid in self.procs.items():
                c = proc_cpu_seconds(pid)
                if c is not None:
                    self.last[name] = c
            if state == 'running' and not self.at_run_start:
                self.at_run_start = dict(self.last)
            if state in ('completed', 'failed', 'stopped') and self.at_run_start and not self.at_run_end:
                self.at_run_end = dict(self.last)
            self._stop.wait(self.period)

    def stop(self) -> dict[str, Any]:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        run = {}
        if self.at_run_start and self.at_run_end:
            run = {n: round(self.at_run_end[n] - self.at_run_start.get(n, 0.0), 3) for n in self.at_run_end}
        return {'total_s': {n: round(v, 3) for n, v in self.last.items()}, 'run_phase_s': run}


# --------------------------------------------------------------------------- distributed runs

def prefix_for(profile: dict[str, Path]) -> Callable[[Any, str], list[str]]:
    """A ``ProcessSpec.argv`` that starts the processes named in ``profile`` (``plant``, ``follower_<n>``, ...)
    under cProfile."""
    from hydro_sync_nodes.nodes.node_set import ProcessSpec

    original = ProcessSpec.argv

    def argv(spec: Any, python: str) -> list[str]:
        words = original(spec, python)
        target = profile.get(spec.name)
        if target is not None:
            words = [words[0], '-m', 'cProfile', '-o', str(target)] + words[1:]
        return words

    return argv


def run_distributed(sc: Any, out: Path, *, mode: str = 'lockstep', profile: dict[str, Path] | None = None,
                    progress: Callable[[dict[str, Any]], None] | None = None,
                    node_params: dict[str, dict[str, Any]] | None = None,
                    followers_per_process: int = 1, layout: str = 'per_node') -> dict[str, Any]:
    """One ``run_system`` run of ``sc`` into ``out`` (replaced), with CPU per process; returns its figures.

    ``profile`` maps node names to cProfile output files (those nodes start under
    ``python -m cProfile``; nothing in the package changes).
    """
    from hydro_sync_nodes.nodes import system

    out = Path(out).absolute()
    for p in (out, out.parent / f'{out.name}.run'):
        if p.exists():
            shutil.rmtree(p)
    sampler = CpuSampler()
    run_dir = out.parent / f'{out.name}.run'

    def started(group: Any) -> None:
        sampler.attach(group, run_dir / 'status.json')

    from hydro_sync_nodes.nodes.node_set import ProcessSpec

    saved = ProcessSpec.argv
    if profile:
        ProcessSpec.argv = prefix_for(profile)  # type: ignore[method-assign]
    t0 = time.monotonic()
    try:
        result = system.run_system(sc, out, mode=mode, startup_timeout=60.0, stall_timeout=10.0,
                                   timeout=90.0 + 40.0 * sc.duration, on_started=started, progress=progress,
                                   node_params=node_params, followers_per_process=followers_per_process,
                                   layout=layout)
    finally:
        ProcessSpec.argv = saved  # type: ignore[method-assign]
        cpu = sampler.stop()
    wall = time.monotonic() - t0
    stats: dict[str, Any] = {}
    if result.metadata.get('run_stats'):
        try:
            stats = json.loads(result.metadata['run_stats'])
        except ValueError:
            stats = {}
    plant = stats.get('plant') or result.stats
    return {
        'ok': result.ok, 'status': result.status, 'problems': result.problems[:5],
        'n_followers': sc.n_followers, 'dt_s': sc.dt, 'duration_s': sc.duration, 'mode': mode,
        'followers_per_process': followers_per_process, 'layout': layout,
        'wall_total_s': round(wall, 2), 'plant': plant, 'recorded': stats.get('recorded', {}),
        'followers': stats.get('followers', {}), 'cpu': cpu, 'run_dir': str(run_dir), 'bag': str(out),
    }


def rtf_of(run: dict[str, Any]) -> float | None:
    v = (run.get('plant') or {}).get('rtf')
    return float(v) if v is not None else None


def write_json(path: Path | None, payload: Any) -> None:
    if path is None:
        return
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload, indent=2, sort_keys=True, default=str) + '\n')
    print(f'figures written to {path}', file=sys.stderr)

