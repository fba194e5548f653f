# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Launch the planner, the arm simulator, the learning controller (and optionally the recorder).

    ros2 launch mtc_planner mtc_demo.launch.py
    ros2 launch mtc_planner mtc_demo.launch.py real_time:=false record:=true
    ros2 launch mtc_planner mtc_demo.launch.py arm:=three_link.yaml

The parameters come from the package's ``config/planner.yaml``, ``config/arm_sim.yaml`` and
``config/ilc.yaml``; ``arm:=FILE`` loads a parameters file after each node's own, the same
arm for all three (``three_link.yaml``, the redundant arm of ``config/arm_three_link.yaml``,
or a path of your own; a bare name is looked up in the package's ``config/``).
Send a goal with ``ros2 topic pub --once /goal geometry_msgs/msg/PointStamped
"{point: {x: 0.075, y: 0.3}}"`` or a request with ``mtc-request``. Without a ROS install,
``mtc-demo`` starts the same processes and runs the demo scenario. Learn a movement by
publishing a ``mtc_planner_msgs/msg/PlanRequest`` on ``/ilc_goal``; progress comes on
``/ilc_iteration``, the result on ``/learned_trajectory``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def _nodes(context):
    """Return the nodes, each with its own parameters file and then the ``arm`` one if given."""
    config = os.path.join(get_package_share_directory('mtc_planner'), 'config')
    arm = LaunchConfiguration('arm').perform(context)
    extra = []
    if arm:
        extra = [arm if os.path.sep in arm else os.path.join(config, arm)]
        if not os.path.isfile(extra[0]):
            raise RuntimeError(f'arm:={arm}: no parameters file {extra[0]}')
    real_time = ParameterValue(LaunchConfiguration('real_time'), value_type=bool)
    return [
        Node(package='mtc_planner', executable='planner_node', name='planner',
             parameters=[os.path.join(config, 'planner.yaml'), *extra], output='screen'),
        Node(package='mtc_planner', executable='arm_sim_node', name='arm_sim',
             parameters=[os.path.join(config, 'arm_sim.yaml'), *extra,
                         {'real_time': real_time}], output='screen'),
        Node(package='mtc_planner', executable='ilc_node', name='ilc',
             parameters=[os.path.join(config, 'ilc.yaml'), *extra], output='screen'),
        Node(package='mtc_planner', executable='recorder_node', name='recorder',
             parameters=[{'output_dir': 'runs'}], output='screen',
             condition=IfCondition(LaunchConfiguration('record'))),
    ]


def generate_launch_description():
    """Return the planner, the simulator, the learning controller and the optional recorder."""
    return LaunchDescription([
        DeclareLaunchArgument('real_time', default_value='true',
                              description='simulate in real time (false: as fast as possible)'),
        DeclareLaunchArgument('record', default_value='false',
                              description='record every topic to MCAP under runs/'),
        DeclareLaunchArgument('arm', default_value='',
                              description='parameters file of another arm for every node, '
                                          'e.g. three_link.yaml (after their own files)'),
        OpaqueFunction(function=_nodes),
    ])
