"""CDR bytes of ``visualization_msgs/msg/MarkerArray`` for the markers of :mod:`hydro_sync_nodes.engine.viz`.

The offline export and the plant node both call :func:`marker_messages` / :func:`encode_marker_array`,
so ``/viz/arms`` carries the same bytes in both bags. Plain little-endian CDR as rosbags and
Fast CDR write it (encapsulation ``00 01 00 00``, primitives aligned to their size from the
start of the body), padded with zeros to a multiple of 4 bytes as DDS carries a payload (a
subscriber receives the padded bytes, so the recorder records them); ``test/bag/test_markers.py``
compares it with rosbags' serializer. No
rosbags or rclpy import, so the plant node stays light.
"""
from __future__ import annotations

import struct
from collections.abc import Iterator, Sequence

from hydro_sync_nodes.engine.viz import FRAME_ID, ArmsView, Marker, viz_steps

__all__ = ['encode_marker_array', 'marker_messages']

_ENCAP_LE = b'\x00\x01\x00\x00'
_NS = 1_000_000_000
_ADD = 0


class _Cdr:
    """An append-only little-endian CDR body."""

    __slots__ = ('buf',)

    def __init__(self) -> None:
        self.buf = bytearray()

    def align(self, n: int) -> None:
        pad = -len(self.buf) % n
        if pad:
            self.buf += b'\x00' * pad

    def pack(self, fmt: str, size: int, *values: float | int) -> None:
        self.align(size)
        self.buf += struct.pack('<' + fmt, *values)

    def string(self, text: str) -> None:
        data = text.encode('utf-8')
        self.pack('I', 4, len(data) + 1)
        self.buf += data + b'\x00'

    def time(self, t_ns: int) -> None:
        sec, nanosec = divmod(t_ns, _NS)
        self.pack('iI', 4, sec, nanosec)


def _marker(out: _Cdr, stamp_ns: int, frame_id: str, m: Marker) -> None:
    out.time(stamp_ns)
    out.string(frame_id)
    out.string(m.ns)
    out.pack('iii', 4, m.id, m.type, _ADD)
    out.pack('7d', 8, *m.position, *m.orientation)
    out.pack('3d', 8, *m.scale)
    out.pack('4f', 4, *m.color)
    out.pack('iI', 4, 0, 0)  # lifetime 0: forever
    out.pack('?', 1, False)  # frame_locked
    out.pack('I', 4, len(m.points))
    for p in m.points:
        out.pack('3d', 8, *p)
    out.pack('I', 4, 0)  # colors
    out.string('')  # texture_resource
    out.time(0)  # texture: sensor_msgs/CompressedImage, empty
    out.string('')
    out.string('')
    out.pack('I', 4, 0)
    out.pack('I', 4, 0)  # uv_coordinates
    out.string(m.text)
    out.string('')  # mesh_resource
    out.string('')  # mesh_file: filename, data
    out.pack('I', 4, 0)
    out.pack('?', 1, False)  # mesh_use_embedded_materials


def encode_marker_array(stamp_ns: int, markers: Sequence[Marker], frame_id: str = FRAME_ID) -> bytes:
    """Serialized ``MarkerArray`` of ``markers``, every header stamped ``stamp_ns`` in ``frame_id``."""
    out = _Cdr()
    out.pack('I', 4, len(markers))
    for m in markers:
        _marker(out, stamp_ns, frame_id, m)
    out.align(4)  # the padding DDS adds to a payload: the same bytes on the wire and in the offline bag
    return _ENCAP_LE + bytes(out.buf)


def marker_messages(view: ArmsView, stamps_ns: Sequence[int], positions: Sequence[Sequence[Sequence[float]]],
                    dt_ns: int) -> Iterator[tuple[int, bytes]]:
    """``(step, bytes)`` of every marker message of a run: ``positions[i][k]`` is arm i's joint positions
    at step k, ``stamps_ns[k]`` its stamp."""
    for k in viz_steps(len(stamps_ns), dt_ns):
        yield k, encode_marker_array(int(stamps_ns[k]), view.markers([arm[k] for arm in positions]))
