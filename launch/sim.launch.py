"""Launch the simulator alone: a B21R-style base with a panoramic camera in the lab scene.

    ros2 launch anglenav_ros sim.launch.py initial_pose:=E real_time_factor:=2.0
    ros2 param set /sim teleport "A"          # put the robot at goal A, at rest

Publishes image (and/or image/compressed), odom (ground truth), truth_bearings, scan
(a 24-beam ring) and /clock; subscribes cmd_vel.  Other nodes should run with use_sim_time:=true.
"""

from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.substitutions import (
    EnvironmentVariable,
    LaunchConfiguration,
    PathJoinSubstitution,
)
from launch_ros.actions import Node
from launch_ros.descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription

SHARE = FindPackageShare("anglenav_ros")


def generate_launch_description() -> LaunchDescription:
    """Return the launch description of the sim node."""
    args = [
        DeclareLaunchArgument(
            "fastdds_profile",
            default_value=EnvironmentVariable(
                "FASTRTPS_DEFAULT_PROFILES_FILE",
                default_value=PathJoinSubstitution(
                    [SHARE, "config", "fastdds_large_images.xml"])),
            description="Fast DDS profile (default: the package's large-image profile, "
                        "16 MB shared memory, unless FASTRTPS_DEFAULT_PROFILES_FILE is set)"),
        DeclareLaunchArgument("initial_pose", default_value="6.0,1.2,1.5708",
                              description="goal name A-F of the scene or 'x,y[,yaw]'"),
        DeclareLaunchArgument("real_time_factor", default_value="1.0",
                              description="simulated seconds per wall second"),
        DeclareLaunchArgument("rate", default_value="10.0",
                              description="camera frames per simulated second"),
        DeclareLaunchArgument("image_format", default_value="raw",
                              description="raw, compressed or both"),
        DeclareLaunchArgument("scene", default_value="",
                              description="scene YAML ('' = the package's lab scene)"),
        DeclareLaunchArgument("cmd_vel_stamped", default_value="false",
                              description="subscribe geometry_msgs/TwistStamped"),
    ]
    sim = Node(
        package="anglenav_ros", executable="sim", name="sim", output="screen",
        emulate_tty=True,
        parameters=[{
            "initial_pose": LaunchConfiguration("initial_pose"),
            "real_time_factor": ParameterValue(LaunchConfiguration("real_time_factor"),
                                               value_type=float),
            "rate": ParameterValue(LaunchConfiguration("rate"), value_type=float),
            "image_format": LaunchConfiguration("image_format"),
            "scene": LaunchConfiguration("scene"),
            "cmd_vel_stamped": ParameterValue(LaunchConfiguration("cmd_vel_stamped"),
                                              value_type=bool),
        }],
    )
    profile = [SetEnvironmentVariable(name, LaunchConfiguration("fastdds_profile"))
               for name in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")]
    return LaunchDescription([*args, *profile, sim])
