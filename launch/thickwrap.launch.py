"""
Launch thickwrap_node, and abduction_source beside it.

Arguments (``ros2 launch thickwrap_ros thickwrap.launch.py --show-args``):

- ``config``: params file of thickwrap_node (default: the shipped ``config/shoulder.yaml``);
- ``namespace``: namespace of both nodes (default: empty, the root namespace);
- ``joint_states``: the JointState topic both nodes use (default ``joint_states``, relative
  to the namespace), e.g. ``/robot/joint_states``;
- ``use_sim_time``: ``true`` takes the time from ``/clock`` (default: ``false``);
- ``rrd_path``: the Rerun recording, ``auto``, a path, or empty for none (default: ``auto``);
- ``rerun_python``: the interpreter of the Rerun writer, for a ROS install whose numpy is
  1.x (``scripts/setup_rerun_venv.sh``; default: empty, the node's own);
- ``start_source``: start abduction_source with the shipped
  ``config/abduction_source.yaml`` (default: ``true``); it excites every muscle of
  ``config`` (``<muscle>/excitation``).

The shipped params files are keyed ``/**:``, so they apply in any namespace. A file keyed
by node name (``thickwrap_node:``) applies only in the root namespace; the node warns
when a params file has no entry for it.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from thickwrap_ros.model.presets import excitation_topics

PACKAGE = 'thickwrap_ros'


def _source(context):
    """abduction_source with an excitation topic for every muscle of the chosen config."""
    topics = excitation_topics(LaunchConfiguration('config').perform(context))
    return [
        Node(
            package=PACKAGE,
            executable='abduction_source',
            namespace=LaunchConfiguration('namespace'),
            parameters=[
                os.path.join(get_package_share_directory(PACKAGE), 'config',
                             'abduction_source.yaml'),
                {
                    'use_sim_time': ParameterValue(
                        LaunchConfiguration('use_sim_time'), value_type=bool
                    ),
                    'excitation_topics': topics,
                },
            ],
            remappings=[('joint_states', LaunchConfiguration('joint_states'))],
            condition=IfCondition(LaunchConfiguration('start_source')),
            output='screen',
        )
    ]


def generate_launch_description():
    node_config = os.path.join(get_package_share_directory(PACKAGE), 'config', 'shoulder.yaml')
    use_sim_time = ParameterValue(LaunchConfiguration('use_sim_time'), value_type=bool)
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                'config', default_value=node_config, description='params file of thickwrap_node'
            ),
            DeclareLaunchArgument(
                'namespace', default_value='', description='namespace of both nodes'
            ),
            DeclareLaunchArgument(
                'joint_states',
                default_value='joint_states',
                description='JointState topic of both nodes (relative to the namespace)',
            ),
            DeclareLaunchArgument(
                'use_sim_time',
                default_value='false',
                choices=['true', 'false'],
                description='take the time from /clock',
            ),
            DeclareLaunchArgument(
                'rrd_path',
                default_value='auto',
                description="Rerun recording: 'auto', a path, or '' for none",
            ),
            DeclareLaunchArgument(
                'rerun_python',
                default_value='',
                description="interpreter of the Rerun writer ('' = the node's own)",
            ),
            DeclareLaunchArgument(
                'start_source',
                default_value='true',
                choices=['true', 'false'],
                description='start abduction_source, exciting every muscle of config',
            ),
            Node(
                package=PACKAGE,
                executable='thickwrap_node',
                namespace=LaunchConfiguration('namespace'),
                parameters=[
                    LaunchConfiguration('config'),
                    {
                        'use_sim_time': use_sim_time,
                        'rrd_path': ParameterValue(
                            LaunchConfiguration('rrd_path'), value_type=str
                        ),
                        'rerun_python': ParameterValue(
                            LaunchConfiguration('rerun_python'), value_type=str
                        ),
                    },
                ],
                remappings=[('joint_states', LaunchConfiguration('joint_states'))],
                output='screen',
            ),
            OpaqueFunction(function=_source),
        ]
    )
