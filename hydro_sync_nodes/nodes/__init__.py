"""The distributed system: one rclpy node per process, thin adapters around the engine's roles.

- :mod:`~hydro_sync_nodes.nodes.leader`: ``/leader/reference`` (:class:`~hydro_sync_nodes.engine.agents.Leader`);
- :mod:`~hydro_sync_nodes.nodes.follower`: one follower's controller (:class:`~hydro_sync_nodes.engine.agents.FollowerAgent`);
- :mod:`~hydro_sync_nodes.nodes.plant`: every follower's plant and ``/clock`` (:class:`~hydro_sync_nodes.engine.agents.PlantSimulator`);
- :mod:`~hydro_sync_nodes.nodes.recorder`: the rosbag2/MCAP bag of the run;
- :mod:`~hydro_sync_nodes.nodes.system`: starts and stops the processes of one run (``hydrosync run``).

:mod:`~hydro_sync_nodes.nodes.graph_spec`, :mod:`~hydro_sync_nodes.nodes.qos` and
:mod:`~hydro_sync_nodes.nodes.params` hold the endpoints, QoS profiles and parameters as data;
``interfaces_doc/nodes.md`` documents them and a test keeps the two in step. Importing this
package does not import rclpy; the node modules do.
"""
