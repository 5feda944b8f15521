"""Launch hexnav: the `hexnav run` ROS 2 node with its parameter file.

    ros2 launch hexnav_bringup hexnav.launch.py
    ros2 launch hexnav_bringup hexnav.launch.py rviz:=true
    ros2 launch hexnav_bringup hexnav.launch.py namespace:=/robot1 \\
        params_file:=/path/to/my_hexnav.yaml hexnav_bin:=/path/to/hexnav

hexnav is a Rust binary, not a ROS package executable: it is started as a
process, `hexnav run --ros-args -r __ns:=<namespace> --params-file
<params_file> -p use_sim_time:=<use_sim_time>`, found on PATH unless
`hexnav_bin` names it. It subscribes to `points`, `odom`, `goal_pose`, `/tf`,
`/tf_static` and publishes `~/path`, `~/gait_plan`, `~/height_map` and
`~/status` (/hexnav/... in the root namespace); see `hexnav run --help`.

Launch arguments:
  namespace     namespace of the node (and of RViz2), default /
  params_file   ROS 2 parameter file, default <share>/config/hexnav.yaml
                (the repository's params/hexnav.yaml: every default)
  use_sim_time  stamp with /clock (bag playback, simulators), default false
  hexnav_bin    the hexnav executable, default `hexnav` (on PATH)
  autostart     configure and activate the managed node at start, default
                true; false leaves it unconfigured for a lifecycle manager
                (`ros2 lifecycle set /hexnav configure`, then `activate`)
  respawn       start hexnav again if it exits (a planner panic exits 1
                after publishing a stop), default false; it restarts it
                after a lifecycle shutdown (exit 0) too
  rviz          also start RViz2 with <share>/config/hexnav.rviz, default false
  rviz_config   the RViz2 configuration, default <share>/config/hexnav.rviz
  foxglove      also start foxglove_bridge (ws://localhost:8765) for
                Foxglove with <share>/config/hexnav.foxglove.json, default false
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory('hexnav_bringup')
    config = os.path.join(share, 'config')

    namespace = LaunchConfiguration('namespace')
    params_file = LaunchConfiguration('params_file')
    use_sim_time = LaunchConfiguration('use_sim_time')
    hexnav_bin = LaunchConfiguration('hexnav_bin')
    autostart = LaunchConfiguration('autostart')
    respawn = LaunchConfiguration('respawn')

    arguments = [
        DeclareLaunchArgument(
            'namespace', default_value='/',
            description='Namespace of hexnav (and of RViz2)'),
        DeclareLaunchArgument(
            'params_file', default_value=os.path.join(config, 'hexnav.yaml'),
            description='ROS 2 parameter file for hexnav (node name hexnav)'),
        DeclareLaunchArgument(
            'use_sim_time', default_value='false',
            choices=['true', 'false'],
            description='Use /clock (bag playback, simulators)'),
        DeclareLaunchArgument(
            'hexnav_bin', default_value='hexnav',
            description='The hexnav executable (a path, or a name on PATH)'),
        DeclareLaunchArgument(
            'autostart', default_value='true', choices=['true', 'false'],
            description='Configure and activate hexnav at start (false: wait for a lifecycle manager)'),
        DeclareLaunchArgument(
            'respawn', default_value='false', choices=['true', 'false'],
            description='Start hexnav again when it exits'),
        DeclareLaunchArgument(
            'rviz', default_value='false', choices=['true', 'false'],
            description='Also start RViz2 with the hexnav view'),
        DeclareLaunchArgument(
            'rviz_config', default_value=os.path.join(config, 'hexnav.rviz'),
            description='RViz2 configuration file'),
        DeclareLaunchArgument(
            'foxglove', default_value='false', choices=['true', 'false'],
            description='Also start foxglove_bridge (port 8765)'),
    ]

    # `hexnav run` handles SIGINT and SIGTERM: it publishes a stop, leaves
    # the DDS graph and prints its summary.
    hexnav = ExecuteProcess(
        cmd=[
            hexnav_bin, 'run', '--autostart', autostart, '--ros-args',
            '-r', ['__ns:=', namespace],
            '--params-file', params_file,
            '-p', ['use_sim_time:=', use_sim_time],
        ],
        name='hexnav',
        output='screen',
        sigterm_timeout='5',
        respawn=respawn,
    )

    # The RViz2 view names its topics relative (points, hexnav/path, ...), so
    # in the node's namespace it shows that namespace's hexnav.
    rviz = Node(
        package='rviz2',
        executable='rviz2',
        name='rviz2',
        namespace=namespace,
        arguments=['-d', LaunchConfiguration('rviz_config')],
        parameters=[{'use_sim_time': use_sim_time}],
        output='screen',
        condition=IfCondition(LaunchConfiguration('rviz')),
    )

    foxglove = Node(
        package='foxglove_bridge',
        executable='foxglove_bridge',
        name='foxglove_bridge',
        parameters=[{'use_sim_time': use_sim_time}],
        output='screen',
        condition=IfCondition(LaunchConfiguration('foxglove')),
    )

    return LaunchDescription(arguments + [hexnav, rviz, foxglove])
