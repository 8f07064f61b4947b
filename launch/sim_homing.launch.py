"""Launch the simulator, the tracker and the homing node: the whole loop, no hardware.

    ros2 launch anglenav_ros sim_homing.launch.py initial_pose:=E real_time_factor:=4.0
    ros2 service call /capture_snapshot std_srvs/srv/Trigger   # at the goal
    ros2 param set /sim teleport "10.0,6.0,3.14"                # somewhere else
    ros2 service call /start_homing std_srvs/srv/Trigger

Every node follows the simulator's /clock (use_sim_time).  Arguments: initial_pose (a
goal name A-F of the scene or 'x,y[,yaw]'), real_time_factor, scene (YAML, '' = the
lab scene), stamped (TwistStamped on cmd_vel, both ends), transport (raw or compressed
images, both ends), tracker_params, homing_params, fastdds_profile.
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
    """Return the launch description of sim + tracker + homing in simulated time."""
    share = FindPackageShare("anglenav_ros")
    stamped = ParameterValue(LaunchConfiguration("stamped"), value_type=bool)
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
                              description="start pose: goal name (A-F) or 'x,y[,yaw]'"),
        DeclareLaunchArgument("real_time_factor", default_value="1.0",
                              description="simulated seconds per wall second"),
        DeclareLaunchArgument("scene", default_value="",
                              description="scene YAML ('' = the package's lab scene)"),
        DeclareLaunchArgument("stamped", default_value="false",
                              description="TwistStamped on cmd_vel (sim and homing)"),
        DeclareLaunchArgument("transport", default_value="raw",
                              description="image transport: the sim publishes it, the "
                                          "tracker subscribes it (raw or compressed)"),
        DeclareLaunchArgument(
            "tracker_params",
            default_value=PathJoinSubstitution([share, "config", "tracker.yaml"]),
            description="tracker parameters"),
        DeclareLaunchArgument(
            "homing_params",
            default_value=PathJoinSubstitution([share, "config", "homing.yaml"]),
            description="homing parameters"),
    ]
    sim = Node(
        package="anglenav_ros", executable="sim", name="sim", output="screen",
        emulate_tty=True,
        parameters=[{
            "initial_pose": LaunchConfiguration("initial_pose"),
            "real_time_factor": ParameterValue(LaunchConfiguration("real_time_factor"),
                                               value_type=float),
            "scene": LaunchConfiguration("scene"),
            "cmd_vel_stamped": stamped,
            "image_format": LaunchConfiguration("transport"),
        }],
    )
    tracker = Node(
        package="anglenav_ros", executable="tracker", name="tracker", output="screen",
        emulate_tty=True,
        parameters=[LaunchConfiguration("tracker_params"),
                    {"use_sim_time": True, "transport": LaunchConfiguration("transport")}],
    )
    homing = Node(
        package="anglenav_ros", executable="homing", name="homing", output="screen",
        emulate_tty=True,
        parameters=[LaunchConfiguration("homing_params"),
                    {"stamped": stamped, "use_sim_time": True}],
    )
    profile = [SetEnvironmentVariable(name, LaunchConfiguration("fastdds_profile"))
               for name in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")]
    return LaunchDescription([*args, *profile, sim, tracker, homing])
