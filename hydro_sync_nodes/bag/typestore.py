"""The one ROS 2 Jazzy typestore of the bag layer, and the schema text and type hash derived from it.

The typestore is built once and then passed explicitly (``typestore=``) to every writer, reader
and serializer; nothing in this package looks it up implicitly.
"""
from __future__ import annotations

from functools import cache
from typing import TYPE_CHECKING

from rosbags.typesys import Stores, get_typestore

from .errors import BagFormatError

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

__all__ = ['SCHEMA_ENCODING', 'jazzy_typestore', 'msgdef_ros2', 'type_hash']

SCHEMA_ENCODING = 'ros2msg'
"""MCAP schema encoding of every schema written here (``.msg`` text with nested definitions)."""


@cache
def jazzy_typestore() -> Typestore:
    """Return the rosbags typestore of ROS 2 Jazzy (built on first call, then reused)."""
    return get_typestore(Stores.ROS2_JAZZY)


def _require(typestore: Typestore, msgtype: str) -> None:
    if msgtype not in typestore.types:
        msg = f'message type {msgtype!r} is not in the typestore.'
        raise BagFormatError(msg)


def msgdef_ros2(typestore: Typestore, msgtype: str) -> str:
    """Return the ``ros2msg`` schema text of ``msgtype`` with every nested definition appended.

    The text is the top-level ``.msg`` followed, for each nested type, by a line of 80 ``=``,
    a line ``MSG: pkg/Name`` and that type's ``.msg`` (the layout Foxglove, PlotJuggler and
    ``mcap_ros2`` parse).

    Args:
        typestore: typestore from :func:`jazzy_typestore` (or another ROS 2 store).
        msgtype: full type name, e.g. ``'sensor_msgs/msg/JointState'``.

    Raises:
        BagFormatError: ``msgtype`` is unknown to the typestore.
    """
    _require(typestore, msgtype)
    text, _ = typestore.generate_msgdef(msgtype, ros_version=2)
    return text


def type_hash(typestore: Typestore, msgtype: str) -> str:
    """Return the ``RIHS01_<sha256 hex>`` type description hash of ``msgtype``.

    Raises:
        BagFormatError: ``msgtype`` is unknown to the typestore.
    """
    _require(typestore, msgtype)
    return typestore.hash_rihs01(msgtype)
