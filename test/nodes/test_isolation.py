"""Two systems at once on one machine: each on its own ROS domain, neither sees the other's traffic."""
from __future__ import annotations

import threading

from hydro_sync_nodes.engine.viz import viz_steps
from hydro_sync_nodes.nodes.system import free_domain_id


def test_two_simultaneous_runs_do_not_cross_talk(kit, tmp_path):
    # different controllers and seeds: a single foreign message on any topic would break the equality below
    scenarios = {
        'a': kit.scenario('s0_step_disturbances.yaml', duration=0.3, controller={'name': 'ftsmc'}),
        'b': kit.scenario('s0_step_disturbances.yaml', duration=0.3, controller={'name': 'pid'}, seed=7),
    }
    domains = {'a': free_domain_id()}
    domains['b'] = next(d for d in iter(free_domain_id, None) if d != domains['a'])
    results: dict = {}
    errors: list = []

    def run(name):
        try:
            results[name] = kit.distributed(scenarios[name], tmp_path / f'{name}_dist', domain_id=domains[name])
        except BaseException as exc:  # noqa: BLE001 - reported by the main thread
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(name,)) for name in scenarios]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert not errors, errors
    for name, sc in scenarios.items():
        result = results[name]
        assert result.ok, f'{name}: {result.status}\n{kit.log_tail(result)}'
        assert result.domain_id == domains[name]
        offline = kit.offline_bag(sc, tmp_path / f'{name}_offline')
        markers = len(viz_steps(sc.n_steps, sc.dt_ns))
        assert kit.assert_same_messages(offline, result.bag) == sc.n_steps * (1 + 6 * sc.n_followers) + markers
        assert result.metadata['controller'] == sc.controller.name
