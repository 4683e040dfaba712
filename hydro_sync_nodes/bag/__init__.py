"""Bag I/O: rosbag2 directories with MCAP storage, for the offline engine, the recorder and the scorer.

One ROS 2 Jazzy typestore (:func:`jazzy_typestore`) is passed explicitly to what needs it.
Times are int nanoseconds at this boundary. Every refusal raises :class:`BagFormatError` with a
one-sentence message.

- :class:`BagWriter`: writes a bag (``<name>_0.mcap`` + ``metadata.yaml``), crash-tolerant.
- :func:`write_run`: a :class:`~hydro_sync_nodes.engine.runlog.RunLog` as a bag.
- :func:`read_run`: a bag's contract topics as arrays (:class:`RunData`).
- :func:`bag_info` (:mod:`~hydro_sync_nodes.bag.info`): what a bag holds; :mod:`~hydro_sync_nodes.bag.verify`
  and :mod:`~hydro_sync_nodes.bag.recover` check and rebuild damaged bags.
- :mod:`~hydro_sync_nodes.bag.cdr`: fast CDR codecs for ``JointState`` and ``JointTrajectory``.
- :mod:`~hydro_sync_nodes.bag.records`: MCAP record layouts; :mod:`~hydro_sync_nodes.bag.scan` and
  :mod:`~hydro_sync_nodes.bag.walk`: a fast and a fault-tolerant pass over an MCAP file.

The names below are imported on first use, so importing one submodule (the nodes use
:mod:`~hydro_sync_nodes.bag.cdr`) does not load the MCAP and rosbags libraries.
"""
from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .cdr import (
        decode_joint_state,
        decode_joint_state_batch,
        decode_joint_trajectory,
        decode_joint_trajectory_batch,
        encode_joint_state,
        encode_joint_state_batch,
        encode_joint_trajectory,
        encode_joint_trajectory_batch,
    )
    from .errors import BagFormatError
    from .export import write_run
    from .info import BagInfo, TopicInfo, bag_info
    from .reader import FollowerData, JointStateSeries, RunData, TrajectorySeries, read_run
    from .scan import McapScan, scan_mcap
    from .typestore import jazzy_typestore, msgdef_ros2, type_hash
    from .writer import DEFAULT_CHUNK_SIZE, DEFAULT_QOS, BagSummary, BagWriter

_MODULES = {
    'cdr': ('decode_joint_state', 'decode_joint_state_batch', 'decode_joint_trajectory',
            'decode_joint_trajectory_batch', 'encode_joint_state', 'encode_joint_state_batch',
            'encode_joint_trajectory', 'encode_joint_trajectory_batch'),
    'errors': ('BagFormatError',),
    'export': ('write_run',),
    'info': ('BagInfo', 'TopicInfo', 'bag_info'),
    'reader': ('FollowerData', 'JointStateSeries', 'RunData', 'TrajectorySeries', 'read_run'),
    'scan': ('McapScan', 'scan_mcap'),
    'typestore': ('jazzy_typestore', 'msgdef_ros2', 'type_hash'),
    'writer': ('DEFAULT_CHUNK_SIZE', 'DEFAULT_QOS', 'BagSummary', 'BagWriter'),
}
_HOME = {name: module for module, names in _MODULES.items() for name in names}

__all__ = [
    'DEFAULT_CHUNK_SIZE',
    'DEFAULT_QOS',
    'BagFormatError',
    'BagInfo',
    'BagSummary',
    'BagWriter',
    'FollowerData',
    'JointStateSeries',
    'McapScan',
    'RunData',
    'TopicInfo',
    'TrajectorySeries',
    'bag_info',
    'decode_joint_state',
    'decode_joint_state_batch',
    'decode_joint_trajectory',
    'decode_joint_trajectory_batch',
    'encode_joint_state',
    'encode_joint_state_batch',
    'encode_joint_trajectory',
    'encode_joint_trajectory_batch',
    'jazzy_typestore',
    'msgdef_ros2',
    'read_run',
    'scan_mcap',
    'type_hash',
    'write_run',
]


def __getattr__(name: str) -> Any:
    module = _HOME.get(name)
    if module is None:
        msg = f'module {__name__!r} has no attribute {name!r}'
        raise AttributeError(msg)
    value = getattr(import_module(f'.{module}', __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
