"""Start one distributed run of hydro_sync_nodes, the same processes as `hydrosync run`.

    ros2 launch hydro_sync_nodes hydro_sync.launch.py scenario:=CONFIG.yaml [mode:=lockstep|realtime]
        [namespace:=/cell_a] [layout:=per_node|followers|control] [out:=runs/NAME]
        [recording:=direct|topics] [live_streams:=true|false] [global_topics:=absolute|namespaced]
        [remap:='FROM:=TO FROM2:=TO2'] [plant:=sim|external]
        [command_interface:=joint_state|float64_multi_array]

The node set (which nodes, in which processes, with which parameters) is
``hydro_sync_nodes.nodes.node_set.node_set``, the one `hydrosync run` starts too. The resolved
scenario and the Fast DDS profile go to ``OUT.run/``, the bag to ``OUT`` (default
``runs/<scenario file stem>_<date>_<time>`` in the current directory). The ROS domain and the
discovery range are the shell's (``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE``). Every node
exits once the recorder has closed the bag, and then the launch ends.
"""
import os
import time
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGUMENTS = (  # name, default (None: required), choices, description
    ('scenario', None, None, 'scenario YAML file (config/scenarios/ of the package share has examples)'),
    ('mode', 'lockstep', ['lockstep', 'realtime'], 'lockstep (deterministic, the bag equals `hydrosync sim`) or realtime'),
    ('namespace', '', None, 'ROS namespace of every node and topic, e.g. /cell_a (empty: none)'),
    ('layout', 'per_node', ['per_node', 'followers', 'control'], 'which nodes share a process'),
    ('out', '', None, 'bag directory to create (default: runs/<scenario>_<date>_<time>)'),
    ('recording', 'direct', ['direct', 'topics'],
     'direct: every node hands the recorder its messages over a local socket; topics: the recorder subscribes'),
    ('live_streams', 'false', ['true', 'false'],
     'also publish the topics only the recorder reads (plant_state, plant_internals, controller_state) on DDS'),
    ('global_topics', 'absolute', ['absolute', 'namespaced'],
     'absolute: clock and diagnostics on /clock and /diagnostics, also under a namespace; namespaced: under it'),
    ('remap', '', None, 'topic remappings FROM:=TO of every node, separated by spaces (the bag keeps the contract names)'),
    ('plant', 'sim', ['sim', 'external'],
     'sim: the plant node simulates the arms; external: real arms speak the topics (realtime only, docs/hardware.md)'),
    ('command_interface', 'joint_state', ['joint_state', 'float64_multi_array'],
     'joint_state: JointState on arm_<i>/command; float64_multi_array: arm_<i>/effort_controller/commands'),
)


def _nodes(context, *args, **kwargs):
    from hydro_sync_nodes.engine.scenario import load_scenario
    from hydro_sync_nodes.nodes.node_set import PACKAGE, node_environment, node_set, prepare_run

    value = {name: LaunchConfiguration(name).perform(context) for name, *_ in ARGUMENTS}
    config = Path(value['scenario']).expanduser()
    scenario = load_scenario(config)
    out = Path(value['out'] or f'runs/{config.stem}_{time.strftime("%Y%m%d_%H%M%S")}').expanduser()
    files = prepare_run(scenario, out)
    specs = node_set(scenario.n_followers, files, mode=value['mode'], namespace=value['namespace'],
                     layout=value['layout'], recording=value['recording'],
                     live_streams=value['live_streams'].lower() == 'true', remaps=value['remap'].split(),
                     global_topics=value['global_topics'], plant=value['plant'],
                     command_interface=value['command_interface'])
    env = node_environment(files, os.environ)
    actions = [LogInfo(msg=f'hydro_sync_nodes: {scenario.name}, {len(specs)} processes, bag {files.out}')]
    for spec in specs:
        node = Node(package=PACKAGE, executable=spec.executable, arguments=spec.arguments,
                    ros_arguments=spec.ros_arguments, additional_env=env, output='screen')
        actions.append(node)
        if spec.name == 'recorder':
            actions.append(RegisterEventHandler(OnProcessExit(
                target_action=node, on_exit=[LogInfo(msg=f'hydro_sync_nodes: the recorder closed {files.out}')])))
    return actions


def generate_launch_description():
    declared = []
    for name, default, choices, text in ARGUMENTS:
        if default is None:
            declared.append(DeclareLaunchArgument(name, description=text))
        else:
            declared.append(DeclareLaunchArgument(name, default_value=default, choices=choices, description=text))
    return LaunchDescription([*declared, OpaqueFunction(function=_nodes)])
