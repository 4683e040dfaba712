"""Pure-numpy core: graph, plants, controllers, references, disturbances, metrics.

Nothing under this package imports ROS, rosbags or any I/O library.
"""
