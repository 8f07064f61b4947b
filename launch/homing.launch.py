"""Launch the ``homing`` node alone (bearings come from elsewhere: a tracker, a bag).

    ros2 launch anglenav_ros homing.launch.py cmd_vel:=/b21/cmd_vel
    ros2 launch anglenav_ros homing.launch.py stamped:=true cmd_vel:=/diff_drive_controller/cmd_vel

    ros2 launch anglenav_ros homing.launch.py autostart:=false   # for a lifecycle manager

Arguments: params_file (default: the package's config/homing.yaml, B21R limits),
cmd_vel, bearings and scan (topic remaps), stamped (TwistStamped), base_frame (frame of
TwistStamped and of the scans accepted), autostart (configure and activate at start-up;
false: wait for the lifecycle services), use_sim_time, namespace.
"""

from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    """Return the launch description of the homing node."""
    args = [
        DeclareLaunchArgument(
            "params_file",
            default_value=PathJoinSubstitution(
                [FindPackageShare("anglenav_ros"), "config", "homing.yaml"]),
            description="homing parameters (YAML, /homing: ros__parameters:)"),
        DeclareLaunchArgument("cmd_vel", default_value="cmd_vel",
                              description="topic the base listens on, e.g. /b21/cmd_vel"),
        DeclareLaunchArgument("bearings", default_value="bearings",
                              description="sensor_msgs/JointState landmark bearings"),
        DeclareLaunchArgument("scan", default_value="scan",
                              description="sensor_msgs/LaserScan for the range guard "
                                          "(angles in the base frame)"),
        DeclareLaunchArgument("stamped", default_value="false",
                              description="publish geometry_msgs/TwistStamped"),
        DeclareLaunchArgument("base_frame", default_value="base_link",
                              description="the robot's base frame (REP 105)"),
        DeclareLaunchArgument("autostart", default_value="true",
                              description="configure and activate at start-up (false: "
                                          "a lifecycle manager drives the node)"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              description="follow /clock (simulator or bag playback)"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the node and its topics"),
    ]
    homing = Node(
        package="anglenav_ros", executable="homing", name="homing",
        namespace=LaunchConfiguration("namespace"), output="screen", emulate_tty=True,
        parameters=[
            LaunchConfiguration("params_file"),
            {"stamped": ParameterValue(LaunchConfiguration("stamped"), value_type=bool),
             "base_frame": LaunchConfiguration("base_frame"),
             "autostart": ParameterValue(LaunchConfiguration("autostart"), value_type=bool),
             "use_sim_time": ParameterValue(LaunchConfiguration("use_sim_time"),
                                            value_type=bool)},
        ],
        remappings=[("cmd_vel", LaunchConfiguration("cmd_vel")),
                    ("bearings", LaunchConfiguration("bearings")),
                    ("scan", LaunchConfiguration("scan"))],
    )
    return LaunchDescription([*args, homing])
