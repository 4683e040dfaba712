"""Bag I/O: rosbag2 directories with MCAP storage, for the offline engine, the recorder and the scorer.

One ROS 2 Jazzy typestore (:func:`jazzy_typestore`) is passed explicitly to what needs it.
Times are int nanoseconds at this boundary. Every refusal raises :class:`BagFormatError` with a
one-sentence message.

- :class:`BagWriter`: writes a bag (``<name>_0.mcap`` + ``metadata.yaml``), crash-tolerant.
- :func:`write_run`: a :class:`~hydro_sync_nodes.engine.runlog.RunLog` as a bag.
- :func:`read_run`: a bag's contract topics as arrays (:class:`RunData`); :func:`bag_info`.
- :mod:`~hydro_sync_nodes.bag.cdr`: fast CDR codecs for ``JointState`` and ``JointTrajectory``.
"""
from __future__ import annotations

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
from .reader import (
    BagInfo,
    FollowerData,
    JointStateSeries,
    RunData,
    TopicInfo,
    TrajectorySeries,
    bag_info,
    read_run,
)
from .scan import McapScan, scan_mcap
from .typestore import jazzy_typestore, msgdef_ros2, type_hash
from .writer import DEFAULT_CHUNK_SIZE, DEFAULT_QOS, BagSummary, BagWriter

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
