"""Launch the tracker and the homing node: panoramic images in, base commands out.

    ros2 launch anglenav_ros tracker_homing.launch.py image:=/camera/image_raw \
        cmd_vel:=/b21/cmd_vel

Arguments: image (camera base topic), transport (raw: the tracker subscribes <image>;
compressed: <image>/compressed, as image_transport names them), cmd_vel (base topic),
stamped (TwistStamped), tracker_params / homing_params (YAML,
default: the package's config/tracker.yaml and config/homing.yaml), use_sim_time.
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
    """Return the launch description of tracker + homing."""
    share = FindPackageShare("anglenav_ros")
    sim_time = ParameterValue(LaunchConfiguration("use_sim_time"), value_type=bool)
    args = [
        DeclareLaunchArgument(
            "fastdds_profile",
            default_value=EnvironmentVariable(
                "FASTRTPS_DEFAULT_PROFILES_FILE",
                default_value=PathJoinSubstitution(
                    [SHARE, "config", "fastdds_large_images.xml"])),
            description="Fast DDS profile (default: the package's large-image profile, "
                        "16 MB shared memory, unless FASTRTPS_DEFAULT_PROFILES_FILE is set)"),
        DeclareLaunchArgument("image", default_value="image",
                              description="panoramic camera image topic"),
        DeclareLaunchArgument("transport", default_value="raw",
                              description="image transport of the tracker: raw or compressed"),
        DeclareLaunchArgument("cmd_vel", default_value="cmd_vel",
                              description="topic the base listens on, e.g. /b21/cmd_vel"),
        DeclareLaunchArgument("stamped", default_value="false",
                              description="publish geometry_msgs/TwistStamped"),
        DeclareLaunchArgument(
            "tracker_params",
            default_value=PathJoinSubstitution([share, "config", "tracker.yaml"]),
            description="tracker parameters (colour models, camera model)"),
        DeclareLaunchArgument(
            "homing_params",
            default_value=PathJoinSubstitution([share, "config", "homing.yaml"]),
            description="homing parameters (B21R limits by default)"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              description="follow /clock (simulator or bag playback)"),
    ]
    tracker = Node(
        package="anglenav_ros", executable="tracker", name="tracker", output="screen",
        emulate_tty=True,
        parameters=[LaunchConfiguration("tracker_params"),
                    {"use_sim_time": sim_time, "transport": LaunchConfiguration("transport")}],
        remappings=[("image", LaunchConfiguration("image"))],
    )
    homing = Node(
        package="anglenav_ros", executable="homing", name="homing", output="screen",
        emulate_tty=True,
        parameters=[
            LaunchConfiguration("homing_params"),
            {"stamped": ParameterValue(LaunchConfiguration("stamped"), value_type=bool),
             "use_sim_time": sim_time},
        ],
        remappings=[("cmd_vel", LaunchConfiguration("cmd_vel"))],
    )
    profile = [SetEnvironmentVariable(name, LaunchConfiguration("fastdds_profile"))
               for name in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")]
    return LaunchDescription([*args, *profile, tracker, homing])
