"""``sim`` node: a simulated B21R-style base with a panoramic camera in the lab scene.

Subscribes ``cmd_vel`` (geometry_msgs/Twist, or TwistStamped with ``cmd_vel_stamped``).
Publishes ``image`` (sensor_msgs/Image bgr8) and/or ``image/compressed``
(sensor_msgs/CompressedImage JPEG), sensor-data QoS (the process selects the packaged
Fast DDS large-image profile unless a profiles file is set: raw frames are bigger than
rmw_fastrtps's default shared-memory segment); ``odom`` (nav_msgs/Odometry, the
ground-truth pose, frame ``odom`` -> ``base_link``); ``truth_bearings``
(sensor_msgs/JointState: true bearing per landmark, effort = visible fraction);
``scan`` (sensor_msgs/LaserScan, sensor-data QoS: ``scan_beams`` beams evenly round the
base from -pi, frame ``base_link``, stamped as the image, ``inf`` where walls, landmarks
and distractors are farther than ``scan_range_max``: a B21R's sonar ring for the homing
node's range guard); and ``/clock`` (rosgraph_msgs/Clock).  Other nodes run with
``use_sim_time:=true``; this node drives simulated time itself, ``real_time_factor``
times faster than the wall clock (it slows down, never skips, when rendering cannot
keep up).

Teleport: set the parameter ``teleport`` to a goal name of the scene (``"A"``) or
``"x,y[,yaw]"`` (m, m, rad), e.g. ``ros2 param set /sim teleport "2.0,2.0,0.5"``; the
base is put there at rest.  A command older than ``cmd_timeout`` s (sim time) stops the
base, as a real base driver's watchdog does.  All core work (world, renderer,
kinematics) is in the ROS-free core.
"""

from __future__ import annotations

import argparse
import array
import math
import sys
import time
from typing import Any

import cv2
import numpy as np
import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import CompressedImage, Image, JointState, LaserScan

from anglenav_ros.common.dds_profile import apply_large_image_profile
from anglenav_ros.common.errors import AnglenavError, ConfigError
from anglenav_ros.nav.command_shaping import BaseLimits
from anglenav_ros.sim.kinematics import UnicycleBase
from anglenav_ros.sim.render import Effects, Renderer
from anglenav_ros.sim.world import World, load_lab_world, parse_pose
from anglenav_ros.vision.camera import CatadioptricCamera, CylindricalCamera

_FORMATS = ("raw", "compressed", "both")


def _range(lo: float, hi: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]


_PARAMETERS: dict[str, tuple[Any, ParameterDescriptor]] = {
    "scene": ("", ParameterDescriptor(
        description="scene YAML file ('' = the package's config/lab.yaml); read at start",
        read_only=True)),
    "initial_pose": ("6.0,1.2,1.5708", ParameterDescriptor(
        description="start pose: a goal name of the scene or 'x,y[,yaw]' (m, m, rad)",
        read_only=True)),
    "teleport": ("", ParameterDescriptor(
        description="set to a goal name or 'x,y[,yaw]' to put the base there at rest")),
    "rate": (10.0, ParameterDescriptor(description="camera frames per simulated second",
                                       floating_point_range=_range(0.5, 60.0))),
    "physics_rate": (50.0, ParameterDescriptor(
        description="base integration steps (and /clock messages) per simulated second",
        floating_point_range=_range(5.0, 1000.0), read_only=True)),
    "real_time_factor": (1.0, ParameterDescriptor(
        description="simulated seconds per wall second (e.g. 4 = four times real time)",
        floating_point_range=_range(0.05, 100.0))),
    "image_format": ("raw", ParameterDescriptor(
        description="publish 'raw' (image), 'compressed' (image/compressed) or 'both'")),
    "jpeg_quality": (90, ParameterDescriptor(description="JPEG quality of image/compressed")),
    "camera_model": ("cylindrical", ParameterDescriptor(
        description="'cylindrical' (width x height panorama) or 'catadioptric' (ring image "
                    "ring_size x ring_size, centre in the middle, radii 0.1 and 0.48 of it)",
        read_only=True)),
    "ring_size": (512, ParameterDescriptor(description="catadioptric image size, px",
                                           read_only=True)),
    "width": (1024, ParameterDescriptor(description="panorama width, px", read_only=True)),
    "height": (256, ParameterDescriptor(description="panorama height, px", read_only=True)),
    "noise_sigma": (2.0, ParameterDescriptor(description="sensor noise, grey levels",
                                             floating_point_range=_range(0.0, 50.0))),
    "blur_sigma": (0.6, ParameterDescriptor(description="optical blur, px",
                                            floating_point_range=_range(0.0, 10.0))),
    "exposure_amplitude": (0.08, ParameterDescriptor(
        description="relative swing of the auto-exposure gain",
        floating_point_range=_range(0.0, 0.9))),
    "cmd_timeout": (0.5, ParameterDescriptor(
        description="commands older than this (sim s) stop the base",
        floating_point_range=_range(0.01, 10.0))),
    "cmd_vel_stamped": (False, ParameterDescriptor(
        description="subscribe geometry_msgs/TwistStamped instead of Twist", read_only=True)),
    "max_linear": (0.30, ParameterDescriptor(description="m/s (B21R)",
                                             floating_point_range=_range(0.01, 5.0))),
    "max_angular": (0.1, ParameterDescriptor(description="rad/s (B21R)",
                                             floating_point_range=_range(0.01, 10.0))),
    "max_linear_accel": (0.3, ParameterDescriptor(description="m/s^2",
                                                  floating_point_range=_range(0.01, 10.0))),
    "max_angular_accel": (0.3, ParameterDescriptor(description="rad/s^2",
                                                   floating_point_range=_range(0.01, 10.0))),
    "slip": (0.0, ParameterDescriptor(description="relative wheel slip (std), read at start",
                                      floating_point_range=_range(0.0, 0.5), read_only=True)),
    "seed": (0, ParameterDescriptor(description="seeds noise and slip", read_only=True)),
    "scan_beams": (24, ParameterDescriptor(
        description="beams of the simulated range sensor on topic scan, evenly round the "
                    "base (24: a B21R's sonar ring); 0 = no scan",
        integer_range=[IntegerRange(from_value=0, to_value=3600, step=1)])),
    "scan_range_max": (3.0, ParameterDescriptor(
        description="reach of the simulated range sensor, m (farther: inf, no return)",
        floating_point_range=_range(0.1, 100.0))),
}


def _stamp(t: float) -> TimeMsg:
    sec = int(math.floor(t))
    return TimeMsg(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


class SimNode(Node):
    """Thin wrapper: world + renderer + kinematics of the core, driven in simulated time."""

    def __init__(self) -> None:
        super().__init__("sim")
        for name, (default, descriptor) in _PARAMETERS.items():
            self.declare_parameter(name, default, descriptor)
        p = {name: self.get_parameter(name).value for name in _PARAMETERS}
        problem = self._check(p)
        if problem:
            raise ConfigError(problem)
        self.world = World.from_yaml(p["scene"]) if p["scene"] else load_lab_world()
        self.renderer = Renderer(self.world, self._camera(p), effects=self._effects(p),
                                 seed=int(p["seed"]))
        x, y, yaw = parse_pose(p["initial_pose"], "initial_pose", self.world.goals,
                               default_yaw=0.0)
        self.base = UnicycleBase(self._limits(p), x, y, yaw, seed=int(p["seed"]) + 1,
                                 slip=float(p["slip"]))
        self._p = p
        self.sim_time = 0.0
        self._steps = 0
        self._next_frame = 0.0
        self._command = (0.0, 0.0, 0.0)
        self._command_time = -math.inf
        self.add_on_set_parameters_callback(self._on_set_parameters)
        sensor = qos_profile_sensor_data
        self._image_pub = self.create_publisher(Image, "image", sensor)
        self._compressed_pub = self.create_publisher(CompressedImage, "image/compressed",
                                                     sensor)
        self._odom_pub = self.create_publisher(Odometry, "odom", 10)
        self._truth_pub = self.create_publisher(JointState, "truth_bearings", 10)
        self._scan_pub = self.create_publisher(LaserScan, "scan", sensor)
        self._clock_pub = self.create_publisher(ClockMsg, "/clock", QoSProfile(depth=10))
        if p["cmd_vel_stamped"]:
            self.create_subscription(TwistStamped, "cmd_vel",
                                     lambda m: self._on_cmd(m.twist), 10)
        else:
            self.create_subscription(Twist, "cmd_vel", self._on_cmd, 10)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._wall_start = time.monotonic()
        self._sim_start = 0.0
        self.create_timer(0.002, self._on_tick, clock=self._wall)
        self.get_logger().info(
            f"sim: {self.world.source} at ({x:.2f}, {y:.2f}, {yaw:.2f}), "
            f"{p['camera_model']} camera at {p['rate']} Hz, {p['real_time_factor']}x real time")

    # -- parameters ----------------------------------------------------------------------
    @staticmethod
    def _camera(p: dict[str, Any]) -> CylindricalCamera | CatadioptricCamera:
        if p["camera_model"] == "catadioptric":
            size = int(p["ring_size"])
            centre = (size - 1) / 2.0
            return CatadioptricCamera(cx=centre, cy=centre, r_inner=0.1 * size,
                                      r_outer=0.48 * size, image_width=size,
                                      image_height=size)
        return CylindricalCamera(int(p["width"]), int(p["height"]))

    @staticmethod
    def _effects(p: dict[str, Any]) -> Effects:
        return Effects(exposure_amplitude=float(p["exposure_amplitude"]),
                       noise_sigma=float(p["noise_sigma"]), blur_sigma=float(p["blur_sigma"]))

    @staticmethod
    def _limits(p: dict[str, Any]) -> BaseLimits:
        return BaseLimits(float(p["max_linear"]), float(p["max_angular"]),
                          float(p["max_linear_accel"]), float(p["max_angular_accel"]))

    def _check(self, p: dict[str, Any]) -> str:
        if p["image_format"] not in _FORMATS:
            return f"parameter image_format: expected one of {_FORMATS}, got {p['image_format']!r}"
        if p["camera_model"] not in ("cylindrical", "catadioptric"):
            return (f"parameter camera_model: expected 'cylindrical' or 'catadioptric', got "
                    f"{p['camera_model']!r}")
        if not 64 <= int(p["ring_size"]) <= 4096:
            return f"parameter ring_size: expected 64..4096 px, got {p['ring_size']!r}"
        if not 1 <= int(p["jpeg_quality"]) <= 100:
            return f"parameter jpeg_quality: expected 1..100, got {p['jpeg_quality']!r}"
        if float(p["physics_rate"]) < float(p["rate"]):
            return (f"parameter physics_rate ({p['physics_rate']}) must be >= rate "
                    f"({p['rate']})")
        try:
            self._camera(p)
            self._effects(p)
            self._limits(p)
        except ConfigError as exc:
            return str(exc)
        return ""

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        proposed = dict(self._p)
        for param in params:
            proposed[param.name] = param.value
        problem = self._check(proposed)
        teleport = None
        for param in params:
            if param.name == "teleport" and param.value:
                try:
                    teleport = parse_pose(param.value, "teleport", self.world.goals,
                                          default_yaw=self.base.pose.yaw)
                except ConfigError as exc:
                    problem = str(exc)
        if problem:
            return SetParametersResult(successful=False, reason=problem)
        self._p = proposed
        if teleport is not None:
            self.base.teleport(*teleport)
            self._command = (0.0, 0.0, 0.0)
            self._command_time = -math.inf
            self.get_logger().info(f"teleported to ({teleport[0]:.3f}, {teleport[1]:.3f}, "
                                   f"{teleport[2]:.3f})")
        self.base.limits = self._limits(proposed)
        effects = self._effects(proposed)
        if effects != self.renderer.effects:
            self.renderer.effects = effects
            self.renderer._noise = None  # noqa: SLF001 - regenerate at the new sigma
        if any(param.name == "real_time_factor" for param in params):
            self._wall_start, self._sim_start = time.monotonic(), self.sim_time
        return SetParametersResult(successful=True)

    # -- commands ------------------------------------------------------------------------
    def _on_cmd(self, msg: Twist) -> None:
        values = (msg.linear.x, msg.linear.y, msg.angular.z)
        if not all(math.isfinite(v) for v in values):
            self.get_logger().warning("cmd_vel with a non-finite value ignored; stopping",
                                      throttle_duration_sec=2.0)
            values = (0.0, 0.0, 0.0)
        self._command = values
        self._command_time = self.sim_time

    # -- simulation ----------------------------------------------------------------------
    def _on_tick(self) -> None:
        """Advance simulated time to real_time_factor x wall time (bounded work per tick)."""
        p = self._p
        h = 1.0 / float(p["physics_rate"])
        target = self._sim_start + float(p["real_time_factor"]) * (
            time.monotonic() - self._wall_start)
        budget = time.monotonic() + 0.02  # then let the executor take cmd_vel messages
        while self.sim_time + h <= target and time.monotonic() < budget:
            self._step(h)
        if self.sim_time + h <= target:  # behind: slow down rather than skip physics
            self._wall_start, self._sim_start = time.monotonic(), self.sim_time

    def _step(self, h: float) -> None:
        fresh = self.sim_time - self._command_time <= float(self._p["cmd_timeout"])
        vx, vy, wz = self._command if fresh else (0.0, 0.0, 0.0)
        self.base.step(vx, wz, h, vy=vy)
        self._steps += 1
        self.sim_time = self._steps * h
        stamp = _stamp(self.sim_time)
        self._clock_pub.publish(ClockMsg(clock=stamp))
        if self.sim_time + 1e-9 >= self._next_frame:
            self._next_frame = self.sim_time + 1.0 / float(self._p["rate"])
            self._publish_frame(stamp)

    def _publish_frame(self, stamp: TimeMsg) -> None:
        x, y, yaw = self.base.pose
        frame = self.renderer.render(x, y, yaw, self.sim_time)
        fmt = self._p["image_format"]
        if fmt in ("raw", "both"):
            h, w = frame.image.shape[:2]
            msg = Image(height=h, width=w, encoding="bgr8", is_bigendian=0, step=3 * w)
            msg.header.stamp = stamp
            msg.header.frame_id = "camera"
            data = array.array("B")
            data.frombytes(frame.image.tobytes())
            msg.data = data  # an array.array is taken as is: half the cost of bytes
            self._image_pub.publish(msg)
        if fmt in ("compressed", "both"):
            ok, buffer = cv2.imencode(".jpg", frame.image,
                                      [cv2.IMWRITE_JPEG_QUALITY, int(self._p["jpeg_quality"])])
            if ok:
                cmsg = CompressedImage(format="jpeg")
                cmsg.header.stamp = stamp
                cmsg.header.frame_id = "camera"
                cmsg.data = buffer.tobytes()
                self._compressed_pub.publish(cmsg)
        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id = "odom"
        odom.child_frame_id = "base_link"
        odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
        odom.pose.pose.orientation.z = math.sin(yaw / 2.0)
        odom.pose.pose.orientation.w = math.cos(yaw / 2.0)
        v = self.base.velocity
        odom.twist.twist.linear.x, odom.twist.twist.linear.y = v.vx, v.vy
        odom.twist.twist.angular.z = v.wz
        self._odom_pub.publish(odom)
        truth = JointState()
        truth.header.stamp = stamp
        truth.name = list(frame.truth)
        truth.position = [t.bearing for t in frame.truth.values()]
        truth.effort = [t.visible_fraction for t in frame.truth.values()]
        self._truth_pub.publish(truth)
        if int(self._p["scan_beams"]) > 0:
            self._scan_pub.publish(self._scan(x, y, yaw, stamp))

    def _scan(self, x: float, y: float, yaw: float, stamp: TimeMsg) -> LaserScan:
        """Range sensor reading from the pose: ``World.ranges`` on evenly spaced beams."""
        beams = int(self._p["scan_beams"])
        reach = float(self._p["scan_range_max"])
        increment = 2.0 * math.pi / beams
        angles = -math.pi + increment * np.arange(beams)
        ranges = self.world.ranges(x, y, yaw, angles, reach)
        msg = LaserScan()
        msg.header.stamp = stamp
        msg.header.frame_id = "base_link"
        msg.angle_min = -math.pi
        msg.angle_max = float(angles[-1])
        msg.angle_increment = increment
        msg.scan_time = 1.0 / float(self._p["rate"])
        msg.range_min = 0.0
        msg.range_max = reach
        msg.ranges = [float(r) for r in ranges]  # inf: nothing within range_max
        return msg


def _parser() -> argparse.ArgumentParser:
    return argparse.ArgumentParser(
        prog="sim",
        description="Simulated B21R-style base with a panoramic camera in the lab scene: "
                    "subscribes cmd_vel; publishes image and/or image/compressed, odom "
                    "(ground truth), truth_bearings, scan and /clock (run other nodes with "
                    "use_sim_time:=true).  Teleport: ros2 param set /sim teleport A",
        epilog="ROS arguments: --ros-args -p initial_pose:=E -p real_time_factor:=4.0 "
               "-p scene:=my_scene.yaml -p image_format:=both")


def main(args: list[str] | None = None) -> int:
    """Run the simulator until Ctrl-C / SIGTERM."""
    from rclpy.utilities import remove_ros_args

    _parser().parse_args(remove_ros_args(list(sys.argv if args is None else args))[1:])
    apply_large_image_profile()  # raw frames over 512 KB need it (before rclpy.init)
    rclpy.init(args=args)
    node: SimNode | None = None
    status = 0
    try:
        node = SimNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (AnglenavError, ValueError) as exc:
        print(f"sim: {exc}", flush=True)
        status = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    raise SystemExit(main())
