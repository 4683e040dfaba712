"""Direct recording's socket (nodes/record_link.py): frames arrive whole and in order, a closed link is seen."""
from __future__ import annotations

import time
import uuid

import pytest

from hydro_sync_nodes.nodes.record_link import RecordLink, RecordServer, socket_address


def _wait(cond, timeout=5.0):
    t0 = time.monotonic()
    while not cond():
        if time.monotonic() - t0 > timeout:
            return False
        time.sleep(0.01)
    return True


def test_frames_of_two_nodes_arrive_whole_in_order_and_the_end_of_a_link_is_reported():
    got: list[tuple[int, bytes]] = []
    name = f'unix-abstract:hydrosync-test-{uuid.uuid4().hex}'
    server = RecordServer(name, got.extend)
    try:
        a, b = RecordLink(name, 'cell/plant'), RecordLink(name, 'follower_1')
        assert a.connect() and b.connect()
        big = bytes(range(256)) * 400  # larger than one read of a small socket buffer
        for k in range(500):
            assert a.send(k % 7, k.to_bytes(4, 'little'))  # queued; sent in batches of 256 and by flush
        assert b.send(3, big) and b.flush() and a.flush()
        assert _wait(lambda: len(got) == 501)
        from_a = [(p, d) for p, d in got if d != big]
        assert from_a == [(k % 7, k.to_bytes(4, 'little')) for k in range(500)]
        assert (3, big) in got
        a.close()
        assert _wait(lambda: ('closed', 'cell/plant') in server._events)
        events = server.take_events()
        assert ('open', 'cell/plant') in events and ('open', 'follower_1') in events
        assert events.index(('open', 'cell/plant')) < events.index(('closed', 'cell/plant'))
        assert server.take_events() == []
    finally:
        server.close()


def test_a_link_without_a_recorder_says_why_and_a_dead_recorder_breaks_it_without_raising():
    name = f'unix-abstract:hydrosync-test-{uuid.uuid4().hex}'
    link = RecordLink(name, 'plant')
    assert not link.connect() and 'record socket' in link.error and not link.connected
    server = RecordServer(name, lambda frames: None)
    assert link.connect()
    server.close()
    for _ in range(10000):  # the peer is gone: a send fails once, quietly, and the link stays down
        if not (link.send(0, b'x' * 1000) and link.flush()):
            break
    assert link.broken and not link.connected and not link.connect()


def test_two_recorders_cannot_share_a_socket_name():
    name = f'unix-abstract:hydrosync-test-{uuid.uuid4().hex}'
    server = RecordServer(name, lambda frames: None)
    try:
        with pytest.raises(OSError, match='record socket'):
            RecordServer(name, lambda frames: None)
    finally:
        server.close()
    assert socket_address('unix-abstract:x') == '\0x' and socket_address('/tmp/x.sock') == '/tmp/x.sock'


def test_a_recorded_publisher_sends_every_message_to_the_recorder_and_to_dds_only_when_live():
    from types import SimpleNamespace

    from hydro_sync_nodes.nodes.base import RecordedPublisher

    got: list[tuple[int, bytes]] = []
    name = f'unix-abstract:hydrosync-test-{uuid.uuid4().hex}'
    server = RecordServer(name, got.extend)
    try:
        link = RecordLink(name, 'plant')
        assert link.connect()
        on_dds: list[bytes] = []
        dds = SimpleNamespace(publish=on_dds.append, get_subscription_count=lambda: 0)
        recorder_only = RecordedPublisher(dds, link, 5, live=False)  # plant_state without live_streams
        critical = RecordedPublisher(dds, link, 2, live=True)  # joint_states: the followers read it
        recorder_only.publish(b'state')
        critical.publish(b'measured')
        link.flush()
        assert _wait(lambda: len(got) == 2)
        assert got == [(5, b'state'), (2, b'measured')] and on_dds == [b'measured']
    finally:
        server.close()


def test_a_reader_that_fails_says_why_instead_of_stopping_silently():
    def broken(frames):
        raise OSError('disk full')

    name = f'unix-abstract:hydrosync-test-{uuid.uuid4().hex}'
    server = RecordServer(name, broken)
    try:
        link = RecordLink(name, 'plant')
        assert link.connect() and link.send(0, b'x') and link.flush()
        assert _wait(lambda: bool(server.error))
        assert server.error == 'OSError: disk full'
    finally:
        server.close()
