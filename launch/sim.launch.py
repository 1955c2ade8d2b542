"""
Start fake_laser_node and planner_node with config/nav_subgoal.yaml and a world.

    ros2 launch nav_subgoal sim.launch.py
    ros2 launch nav_subgoal sim.launch.py rviz:=true
    ros2 launch nav_subgoal sim.launch.py world:=/path/to/world.yaml namespace:=robot1
    ros2 launch nav_subgoal sim.launch.py params_file:=/path/to/my_robot.yaml

fake_laser_node publishes the world's goal once (publish_goal), so the robot drives off at
once; send other goals with RViz's 2D Goal Pose tool (fixed frame: odom). ``rviz:=true`` also
starts rviz2 (it must be installed) with config/nav_subgoal.rviz: the scan, the world, the
planner's markers, the travelled path, the robot's odometry and the 2D Goal Pose tool on
/goal_pose, all in the root namespace. A world whose laser is mounted off the robot's centre
needs the same mount in planner_node's laser_* parameters.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Return the launch description: two nodes (and rviz2 when asked), one parameter file."""
    share = get_package_share_directory('nav_subgoal')
    default_params = os.path.join(share, 'config', 'nav_subgoal.yaml')
    rviz_config = os.path.join(share, 'config', 'nav_subgoal.rviz')
    default_world = os.path.join(share, 'config', 'worlds', 'default.yaml')
    world = LaunchConfiguration('world')
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    use_sim_time = LaunchConfiguration('use_sim_time')
    cmd_vel = LaunchConfiguration('cmd_vel_topic')
    return LaunchDescription([
        DeclareLaunchArgument('world', default_value=default_world,
                              description='world YAML or map_server map YAML'),
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='parameter file of both nodes (sections planner_node '
                                          'and fake_laser_node, or /**)'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of both nodes and their topics'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='fake_laser_node publishes /clock; both nodes use it'),
        DeclareLaunchArgument('cmd_vel_topic', default_value='cmd_vel',
                              description='topic of the velocity commands'),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='also start rviz2 with config/nav_subgoal.rviz'),
        Node(
            package='nav_subgoal',
            executable='fake_laser_node',
            name='fake_laser_node',
            namespace=namespace,
            output='screen',
            parameters=[params_file, {'world_file': world, 'publish_goal': True,
                                      'publish_clock': use_sim_time,
                                      'use_sim_time': use_sim_time}],
            remappings=[('cmd_vel', cmd_vel)],
        ),
        Node(
            package='nav_subgoal',
            executable='planner_node',
            name='planner_node',
            namespace=namespace,
            output='screen',
            parameters=[params_file, {'use_sim_time': use_sim_time}],
            remappings=[('cmd_vel', cmd_vel)],
        ),
        Node(
            package='rviz2',
            executable='rviz2',
            name='rviz2',
            output='screen',
            arguments=['-d', rviz_config],
            parameters=[{'use_sim_time': use_sim_time}],
            condition=IfCondition(LaunchConfiguration('rviz')),
        ),
    ])
