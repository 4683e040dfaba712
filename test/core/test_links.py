"""Link faults: deterministic per-step delivery schedules shared by the offline engine and the nodes."""
from __future__ import annotations

import numpy as np
import pytest

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.links import LinkFault, LinkSchedule


@pytest.mark.parametrize('lag', [0, 1])
def test_a_perfect_link_delivers_the_step_of_the_neighbour_data_rule(lag):
    sched = LinkSchedule(None, 100, lag, 1e-3, 0)
    assert all(sched.source(k) == (k - lag if k - lag >= 0 else None) for k in range(100))
    assert sched.dropped == 0


def test_drops_are_seeded_per_link_and_keep_the_last_delivery():
    fault = LinkFault(source=1, target=0, drop=0.3)
    a = LinkSchedule(fault, 20_000, 1, 1e-3, seed=4)
    b = LinkSchedule(fault, 20_000, 1, 1e-3, seed=4)
    other_link = LinkSchedule(LinkFault(source=2, target=0, drop=0.3), 20_000, 1, 1e-3, seed=4)
    assert np.array_equal(a.delivered, b.delivered)  # deterministic
    assert not np.array_equal(a.delivered, other_link.delivered)  # independent per link
    assert 0.28 < a.dropped / 20_000 < 0.32
    for k in range(1, 20_000):
        m = a.source(k)
        # the newest delivered step at or before k - 1
        older = np.flatnonzero(a.delivered[:k])
        assert m == (int(older[-1]) if older.size else None)


def test_delay_and_outages():
    fault = LinkFault(source=0, target=1, delay_steps=5, outages=((0.010, 0.020),))
    sched = LinkSchedule(fault, 100, 1, 1e-3, seed=0)
    assert [sched.source(k) for k in range(7)] == [None] * 6 + [0]
    assert sched.source(30) == 24
    # steps 10..19 were sent during the outage and never arrive: the follower keeps step 9
    assert all(sched.source(k) == 9 for k in range(15, 26))
    assert sched.source(26) == 20
    assert sched.dropped == 10


@pytest.mark.parametrize('kwargs, match', [
    ({'drop': 1.0}, 'drop must be in'),
    ({'drop': -0.1}, 'drop must be in'),
    ({'delay_steps': -1}, 'delay_steps'),
    ({'outages': ((0.5, 0.2),)}, 'outage'),
])
def test_bad_faults_are_refused(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        LinkFault(0, 1, **kwargs).validate()
