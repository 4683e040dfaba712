"""hydro_sync_nodes: synchronized hydraulic multi-arm robots, simulated, controlled and scored.

Layers (dependencies point one way): ``core`` (pure numpy) -> ``engine`` (offline
simulation) -> ``bag`` (rosbag2/MCAP I/O) / ``nodes`` (rclpy adapters) -> ``cli``.
"""

__version__ = '0.1.0'
