"""In-process delivery between nodes sharing a process (nodes/base.py LocalBus, graph_spec.local_topics)."""
from __future__ import annotations

from types import SimpleNamespace

from hydro_sync_nodes.nodes import graph_spec
from hydro_sync_nodes.nodes.base import LocalBus, LocalPublisher


class _Finished:
    def __init__(self, done: bool = False) -> None:
        self._done = done

    def done(self) -> bool:
        return self._done


def _node(done: bool = False):
    return SimpleNamespace(finished=_Finished(done))


def test_a_message_posted_in_a_callback_is_delivered_after_it_returns_in_order():
    bus = LocalBus()
    bus.nodes = frozenset({'plant', 'follower_1'})
    log: list[str] = []
    plant, follower, gone = _node(), _node(), _node(done=True)

    def on_state(data: bytes) -> None:  # the follower answers while the bus delivers
        log.append(f'state {data.decode()}')
        bus.post('arm_1/command', b'u' + data)

    bus.subscribe('arm_1/joint_states', follower, on_state)
    bus.subscribe('arm_1/joint_states', gone, lambda data: log.append('finished node'))
    bus.subscribe('arm_1/command', plant, lambda data: log.append(f'command {data.decode()}'))

    def step() -> None:
        bus.post('arm_1/joint_states', b'0')
        bus.post('arm_1/joint_states', b'1')
        log.append('step returns')

    bus.wrap(step)()
    assert log == ['step returns', 'state 0', 'state 1', 'command u0', 'command u1']


def test_a_bus_without_local_nodes_or_links_leaves_callbacks_unwrapped():
    bus = LocalBus()
    fn = print
    assert bus.wrap(fn) is fn
    flushed = []
    bus.flushers.append(lambda: flushed.append(1))
    bus.wrap(lambda: None)()
    assert flushed == [1]  # a record link sends once per callback


def test_an_in_process_topic_goes_on_dds_only_for_a_subscriber_elsewhere():
    sent = []
    dds = SimpleNamespace(publish=sent.append, get_subscription_count=lambda: subscribers[0])
    subscribers = [0]
    bus = LocalBus()
    local = LocalPublisher(dds, bus, 'arm_1/joint_states', remote=False)
    local.publish(b'a')
    assert sent == []
    subscribers[0] = 1  # a tool subscribes from outside: seen within the check interval
    for _ in range(200):
        local.publish(b'b')
    assert sent and set(sent) == {b'b'}
    remote = LocalPublisher(dds, bus, 'arm_1/joint_states', remote=True)
    remote.publish(b'c')
    assert sent[-1] == b'c'


def test_local_topics_and_the_matches_a_shared_process_expects(kit):
    topo = kit.scenario('s0_step_disturbances.yaml', duration=0.1).topology
    control = ['plant', 'leader', 'follower_1', 'follower_2', 'follower_3']
    local = graph_spec.local_topics(topo, control, 'direct')
    assert {'clock', 'leader/reference', 'arm_2/joint_states', 'arm_2/command', 'arm_2/shared_state'} <= local
    assert not local & {'diagnostics', 'arm_1/plant_state', graph_spec.TOPIC_NODE_STATUS}  # no reader in there
    assert graph_spec.local_topics(topo, ['plant'], 'direct') == frozenset()
    m = graph_spec.expected_matches(topo, 'follower_1', 'direct', control)
    assert ('sub', 'arm_1/joint_states') not in m and m[('pub', 'arm_1/command')] == 0
    # through topics the recorder (its own process) still subscribes: one match each
    m = graph_spec.expected_matches(topo, 'follower_1', 'topics', control)
    assert m[('pub', 'arm_1/command')] == 1 and ('sub', 'leader/reference') not in m
    followers = graph_spec.local_topics(topo, control[2:], 'direct')
    assert followers == {'arm_1/shared_state', 'arm_2/shared_state', 'arm_3/shared_state'}
