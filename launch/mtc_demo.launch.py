# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Launch the planner, the arm simulator, the learning controller (and optionally the recorder).

    ros2 launch mtc_planner mtc_demo.launch.py
    ros2 launch mtc_planner mtc_demo.launch.py real_time:=false record:=true

The parameters come from the package's ``config/planner.yaml``, ``config/arm_sim.yaml`` and
``config/ilc.yaml``.
Send a goal with ``ros2 topic pub --once /goal geometry_msgs/msg/PointStamped
"{point: {x: 0.075, y: 0.3}}"`` or a request with ``mtc-request``. Without a ROS install,
``mtc-demo`` starts the same processes and runs the demo scenario. Learn a movement by
publishing a ``mtc_planner_msgs/msg/PlanRequest`` on ``/ilc_goal``; progress comes on
``/ilc_iteration``, the result on ``/learned_trajectory``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    """Return the planner, the simulator, the learning controller and the optional recorder."""
    config = os.path.join(get_package_share_directory('mtc_planner'), 'config')
    real_time = ParameterValue(LaunchConfiguration('real_time'), value_type=bool)
    return LaunchDescription([
        DeclareLaunchArgument('real_time', default_value='true',
                              description='simulate in real time (false: as fast as possible)'),
        DeclareLaunchArgument('record', default_value='false',
                              description='record every topic to MCAP under runs/'),
        Node(package='mtc_planner', executable='planner_node', name='planner',
             parameters=[os.path.join(config, 'planner.yaml')], output='screen'),
        Node(package='mtc_planner', executable='arm_sim_node', name='arm_sim',
             parameters=[os.path.join(config, 'arm_sim.yaml'), {'real_time': real_time}],
             output='screen'),
        Node(package='mtc_planner', executable='ilc_node', name='ilc',
             parameters=[os.path.join(config, 'ilc.yaml')], output='screen'),
        Node(package='mtc_planner', executable='recorder_node', name='recorder',
             parameters=[{'output_dir': 'runs'}], output='screen',
             condition=IfCondition(LaunchConfiguration('record'))),
    ])
