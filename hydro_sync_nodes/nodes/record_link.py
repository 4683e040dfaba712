"""Direct recording: every node hands the recorder the bytes of each message it publishes on a
recorded topic over a local stream socket, instead of the recorder subscribing to the topics.

Why: in a lockstep step of S0 most DDS deliveries went to the recorder alone (19 of 35), each one
an executor wake-up and a Python callback in the recorder and a send in the publisher. Over a
socket a message costs one ``sendmsg`` in the node and a share of one ``recv`` in the recorder's
reader thread; topics that only the recorder reads (``plant_state``, ``plant_internals``,
``controller_state``) are then not published on DDS at all unless ``live_streams`` is set.

Wire format: frames of ``<u16 topic position, u32 length>`` then the message's CDR bytes (the
bytes the publisher gives DDS, so the bag holds exactly what a subscription would have recorded).
The topic position indexes :func:`~hydro_sync_nodes.contract.run_topics`; a first frame with
position :data:`HELLO` carries the node's name. A node that dies closes its socket: the recorder
sees the end of the stream at once (sooner than a liveliness lease) and treats the node's topics
as a lost publisher's.

The socket is local to the machine: nodes on other hosts record through topics
(``record_socket`` empty, the default of a node started alone). ``unix-abstract:NAME`` is a Linux
abstract socket (nothing is left in the file system after a crash); any other value is a file path.
"""
from __future__ import annotations

import selectors
import socket
import struct
import threading
from collections.abc import Callable

__all__ = ['ABSTRACT', 'HELLO', 'RecordLink', 'RecordServer', 'socket_address']

HELLO = 0xFFFF
ABSTRACT = 'unix-abstract:'
_HEAD = struct.Struct('<HI')
_SEND_BUFFER = 4 << 20  # a node blocks only if the recorder falls this far behind [B]
_READ = 1 << 20
_MAX_PENDING = 512  # buffers in one sendmsg (the kernel takes up to 1024)
_GATHER = 0.002  # after a read, let this much arrive before the next one: a wake-up per batch, not per message [s]


def socket_address(name: str) -> str:
    """The ``AF_UNIX`` address of a ``record_socket`` value (``unix-abstract:NAME``: abstract)."""
    return '\0' + name[len(ABSTRACT):] if name.startswith(ABSTRACT) else name


class RecordLink:
    """A node's end: connect once the recorder listens, then :meth:`send` every recorded message."""

    def __init__(self, name: str, node: str) -> None:
        self.name = name
        self.node = node
        self.sock: socket.socket | None = None
        self.error = ''  # why the link is down (the last failed connect, or the broken stream)
        self.broken = False
        self.sent = 0
        self._pending: list[bytes] = []  # frame heads and messages not sent yet

    @property
    def connected(self) -> bool:
        return self.sock is not None

    def connect(self) -> bool:
        """Try to connect (non-blocking for the caller: one attempt); True once connected."""
        if self.sock is not None:
            return True
        if self.broken:
            return False
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            s.connect(socket_address(self.name))
            s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, _SEND_BUFFER)
            hello = self.node.encode()
            s.sendall(_HEAD.pack(HELLO, len(hello)) + hello)
        except OSError as exc:
            s.close()
            self.error = f'record socket {self.name}: {exc.strerror or exc}'
            return False
        self.sock = s
        self.error = ''
        return True

    def send(self, pos: int, data: bytes) -> bool:
        """Queue one message of topic position ``pos`` (sent by :meth:`flush`); False if the link is down."""
        if self.sock is None:
            return False
        pending = self._pending
        pending.append(_HEAD.pack(pos, len(data)))
        pending.append(data)
        self.sent += 1
        if len(pending) >= _MAX_PENDING:
            return self.flush()
        return True

    def flush(self) -> bool:
        """Send every queued message in one call; False (and the link is down) if the recorder is gone."""
        pending = self._pending
        s = self.sock
        if not pending or s is None:
            pending.clear()
            return s is not None
        try:
            n = s.sendmsg(pending)
            total = sum(len(b) for b in pending)
            if n < total:  # a signal cut the write short: send the rest
                s.sendall(b''.join(pending)[n:])
        except OSError as exc:
            self.error = f'record socket {self.name}: {exc.strerror or exc}'
            self.broken = True
            self.sock = None
            s.close()
            return False
        finally:
            pending.clear()
        return True

    def close(self) -> None:
        self.flush()
        if self.sock is not None:
            self.sock.close()
            self.sock = None


class RecordServer:
    """The recorder's end: a reader thread that accepts the nodes and hands over their frames.

    ``on_messages(frames)`` gets lists of ``(topic position, bytes)`` as they arrive (in the reader
    thread; the caller locks what it shares). ``events`` collects ``('open' | 'closed', node name)``
    for the executor thread to act on (:meth:`take_events`).
    """

    def __init__(self, name: str, on_messages: Callable[[list[tuple[int, bytes]]], None]) -> None:
        self.name = name
        self._on_messages = on_messages
        self._listen = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            self._listen.bind(socket_address(name))
        except OSError as exc:
            self._listen.close()
            raise OSError(f'record socket {name}: {exc.strerror or exc}') from None
        self._listen.listen(64)
        self._events: list[tuple[str, str]] = []
        self._events_lock = threading.Lock()
        self._stop = threading.Event()
        self.n_frames = 0
        self.bad_frames = 0
        self.error = ''  # why the reader thread stopped early (the recorder fails the run with it)
        self._thread = threading.Thread(target=self._serve, name='record-link', daemon=True)
        self._thread.start()

    def take_events(self) -> list[tuple[str, str]]:
        with self._events_lock:
            out, self._events = self._events, []
        return out

    def _event(self, kind: str, node: str) -> None:
        with self._events_lock:
            self._events.append((kind, node))

    def _serve(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self._listen, selectors.EVENT_READ, None)
        state: dict[socket.socket, list] = {}  # connection -> [buffer, node name]
        try:
            self._loop(sel, state)
        except Exception as exc:  # noqa: BLE001 - the recorder reports it; a silent thread would stall the run
            self.error = f'{type(exc).__name__}: {exc}'
        finally:
            for conn in state:
                conn.close()
            sel.close()

    def _loop(self, sel: selectors.BaseSelector, state: dict[socket.socket, list]) -> None:
        while not self._stop.is_set():
            for key, _ in sel.select(timeout=0.1):
                if key.data is None:
                    conn, _ = self._listen.accept()
                    state[conn] = [bytearray(), '']
                    sel.register(conn, selectors.EVENT_READ, True)
                    continue
                conn = key.fileobj  # type: ignore[assignment]
                entry = state[conn]
                try:
                    chunk = conn.recv(_READ)
                except OSError:
                    chunk = b''
                if chunk:
                    entry[0] += chunk
                    self._frames(entry)
                else:
                    sel.unregister(conn)
                    conn.close()
                    del state[conn]
                    if entry[1]:
                        self._event('closed', entry[1])
            self._stop.wait(_GATHER)

    def _frames(self, entry: list) -> None:
        buf: bytearray = entry[0]
        off, end = 0, len(buf)
        frames: list[tuple[int, bytes]] = []
        head = _HEAD.size
        while end - off >= head:
            pos, n = _HEAD.unpack_from(buf, off)
            if end - off - head < n:
                break
            data = bytes(buf[off + head:off + head + n])
            off += head + n
            if pos == HELLO:
                entry[1] = data.decode(errors='replace')
                self._event('open', entry[1])
            else:
                frames.append((pos, data))
        del buf[:off]
        if frames:
            self.n_frames += len(frames)
            self._on_messages(frames)

    def close(self) -> None:
        """Stop the reader thread (messages still in flight are not read) and stop listening."""
        self._stop.set()
        self._thread.join(timeout=1.0)
        self._listen.close()
