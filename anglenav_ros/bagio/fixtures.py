"""Generate the replay bags of ``bags/`` with the simulator's renderer (deterministic).

``python -m anglenav_ros.bagio.fixtures --out bags/`` rebuilds every bag; ``--only NAME``
rebuilds some; ``--evaluate`` runs the tracker core over them against ground truth.
Each bag holds, per frame and with one shared stamp:

* ``/image/compressed`` (sensor_msgs/CompressedImage, JPEG, ``bgr8; jpeg compressed bgr8``),
* ``/odom`` (nav_msgs/Odometry, ground-truth pose in the room frame ``odom``),
* ``/bearings_truth`` (sensor_msgs/JointState: name = landmark id, position = true
  bearing (rad, as in docs/conventions.md), effort = visible fraction of the landmark).

The scenario, camera model and the times of its events are in the metadata's
``custom_data`` (JSON strings), so tests need nothing but the bag.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

__all__ = ["SCENARIOS", "T0_NS", "Frame", "camera_config", "evaluate_tracker", "main",
           "write_bag"]

#: Bag time of the first frame: fixed, so regenerated bags are identical.
T0_NS = 1_700_000_000 * 1_000_000_000
IMAGE_TOPIC = "/image/compressed"
ODOM_TOPIC = "/odom"
TRUTH_TOPIC = "/bearings_truth"
JPEG_FORMAT = "bgr8; jpeg compressed bgr8"
JPEG_QUALITY = 90
FRAME_RATE = 5.0  # Hz, frames in every bag


@dataclass
class Frame:
    """One recorded frame: time (s from the bag start), pose, image and ground truth."""

    t: float
    pose: tuple[float, float, float]
    truth: dict[str, tuple[float, float]]  # id -> (bearing rad, visible fraction)
    data: bytes  # the CompressedImage payload
    format: str = JPEG_FORMAT
    velocity: tuple[float, float] = (0.0, 0.0)  # (vx, wz) at this frame


def camera_config(camera: Any | None) -> dict[str, Any]:
    """Describe the camera model as in the tracker's config (camera_from_config)."""
    if camera is None:
        return {"model": "cylindrical", "width": 1024, "height": 256, "offset": 0.0,
                "direction": 1}
    return {"model": "catadioptric", "cx": camera.cx, "cy": camera.cy,
            "r_inner": camera.r_inner, "r_outer": camera.r_outer, "offset": camera.offset,
            "direction": camera.direction, "image_width": camera.image_width,
            "image_height": camera.image_height}


def encode_jpeg(image: np.ndarray) -> bytes:
    """JPEG-encode a BGR image at the bags' quality."""
    ok, buffer = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return buffer.tobytes()


def _frame(renderer: Any, pose: tuple[float, float, float], t: float, scene_t: float | None = None,
           gain: float = 1.0, velocity: tuple[float, float] = (0.0, 0.0)) -> Frame:
    rendered = renderer.render(*pose, t=t if scene_t is None else scene_t)
    image = rendered.image
    if gain != 1.0:
        image = np.clip(image.astype(np.float32) * gain, 0, 255).astype(np.uint8)
    truth = {k: (float(v.bearing), float(v.visible_fraction)) for k, v in rendered.truth.items()}
    return Frame(t=t, pose=tuple(float(p) for p in pose), truth=truth,  # type: ignore[arg-type]
                 data=encode_jpeg(image), velocity=velocity)


def _lab() -> Any:
    from anglenav_ros.sim.world import load_lab_world

    return load_lab_world("lab")


def _renderer(world: Any, seed: int, camera: Any = None) -> Any:
    from anglenav_ros.sim.render import Renderer

    return Renderer(world, camera=camera, seed=seed)


# --------------------------------------------------------------------------- scenarios


STILL_YAWS = (0.0, 1.05, 2.1, -2.95, -1.6, 3.1)


def still_views() -> tuple[list[Frame], dict[str, Any]]:
    """Still views at each marked goal A-F, six headings each (tracker accuracy)."""
    world = _lab()
    renderer = _renderer(world, seed=11)
    frames: list[Frame] = []
    views: dict[str, list[float]] = {}
    for name in sorted(world.goals):
        x, y = world.goals[name]
        start = len(frames) / FRAME_RATE
        for yaw in STILL_YAWS:
            frames.append(_frame(renderer, (x, y, yaw), len(frames) / FRAME_RATE))
        views[name] = [start, len(frames) / FRAME_RATE]
    return frames, {"views": views, "yaws": list(STILL_YAWS)}


HOMING_GOAL = "A"
HOMING_START = (4.6, 3.3, 0.55)
GOAL_VIEW_SECONDS = 2.0


def homing_run() -> tuple[list[Frame], dict[str, Any]]:
    """Record a full homing run to goal A: 2 s of the goal view, then the run from a start.

    The run is closed loop in simulation: exact bearings -> hybrid automaton (Sec. IV)
    -> command shaper -> unicycle base at the B21R's limits, 10 Hz control, 5 Hz frames.
    """
    from anglenav_ros.nav.automaton import HybridAutomaton, State
    from anglenav_ros.nav.command_shaping import BaseLimits, CommandShaper
    from anglenav_ros.nav.snapshot import Snapshot
    from anglenav_ros.sim.kinematics import UnicycleBase

    world = _lab()
    renderer = _renderer(world, seed=12)
    gx, gy = world.goals[HOMING_GOAL]
    goal_pose = (gx, gy, 0.0)
    frames = [_frame(renderer, goal_pose, i / FRAME_RATE)
              for i in range(int(GOAL_VIEW_SECONDS * FRAME_RATE))]
    ids = world.landmark_ids
    goal = Snapshot.from_mapping(world.true_bearings(*goal_pose), ids)
    automaton = HybridAutomaton(goal)
    shaper = CommandShaper(BaseLimits())
    base = UnicycleBase(BaseLimits(), *HOMING_START)
    dt = 0.1
    t = GOAL_VIEW_SECONDS
    steps_per_frame = int(round(1.0 / (FRAME_RATE * dt)))
    step = 0
    reached_at = None
    velocity = (0.0, 0.0)
    while t < GOAL_VIEW_SECONDS + 60.0:
        pose = (base.pose.x, base.pose.y, base.pose.yaw)
        if step % steps_per_frame == 0:
            frames.append(_frame(renderer, pose, t, velocity=velocity))
            if reached_at is not None and t - reached_at >= 1.0:
                break
        decision = automaton.step(Snapshot.from_mapping(world.true_bearings(*pose), ids))
        if decision.state == State.REACHED and reached_at is None:
            reached_at = t
        command = shaper.step(decision.motion, dt)
        velocity = (float(command.vx), float(command.wz))
        base.step(command.vx, command.wz, dt)
        t += dt
        step += 1
    final = frames[-1].pose
    return frames, {"goal": HOMING_GOAL, "goal_pose": list(goal_pose),
                    "start_pose": list(HOMING_START),
                    "goal_view": [0.0, GOAL_VIEW_SECONDS],
                    "reached": reached_at is not None,
                    "final_error_m": math.hypot(final[0] - gx, final[1] - gy)}


OCCLUDED_LANDMARK = "L2"
OCCLUSION_ROBOT = (4.6, 3.3, 0.55)
HIDDEN_FRACTION = 0.02  # a landmark with less of its silhouette in view counts as hidden
OCCLUSION_SCHEDULE = (2.0, 5.0)  # s: the person arrives in front of L2, then stays this long


def _occlusion_scene_time(t: float, travel: float) -> float:
    """Scene time for the walking person: walk in, stand, walk back out."""
    arrive, hold = OCCLUSION_SCHEDULE
    if t < arrive:
        return 0.0
    if t < arrive + travel:
        return t - arrive
    if t < arrive + travel + hold:
        return travel
    return min(2.0 * travel, t - arrive - hold)


def occluded_landmark() -> tuple[list[Frame], dict[str, Any]]:
    """Record a person walking between the robot and L2, standing there 5 s, leaving."""
    from anglenav_ros.sim.world import Occluder

    world = _lab()
    rx, ry, _ = OCCLUSION_ROBOT
    lm = world.landmark(OCCLUDED_LANDMARK)
    # blocking point 40 % of the way to the landmark; walk in from 1.2 m to the side
    bx, by = rx + 0.4 * (lm.x - rx), ry + 0.4 * (lm.y - ry)
    nx, ny = -(lm.y - ry), lm.x - rx
    norm = math.hypot(nx, ny)
    side = (bx + 1.2 * nx / norm, by + 1.2 * ny / norm)
    speed = 0.8
    travel = 1.2 / speed
    # A person in a long coat: the renderer composes the legs and torso cylinders as
    # independent occluders, so a near-zero waist keeps its visibility truth exact.
    person = Occluder(ident="person", waypoints=(side, (bx, by)), speed=speed, waist=0.02,
                      shirt=(60, 50, 110))
    scene = replace(world, occluders=(person,))
    renderer = _renderer(scene, seed=13)
    duration = OCCLUSION_SCHEDULE[0] + 2 * travel + OCCLUSION_SCHEDULE[1] + 2.0
    frames = []
    for i in range(int(duration * FRAME_RATE)):
        t = i / FRAME_RATE
        frames.append(_frame(renderer, OCCLUSION_ROBOT, t,
                             scene_t=_occlusion_scene_time(t, travel)))
    hidden = [f.t for f in frames if f.truth[OCCLUDED_LANDMARK][1] < HIDDEN_FRACTION]
    return frames, {"landmark": OCCLUDED_LANDMARK, "robot_pose": list(OCCLUSION_ROBOT),
                    "goal": HOMING_GOAL,
                    "hidden": [min(hidden), max(hidden)] if hidden else []}


LIGHTING = ((0.0, 1.0), (2.0, 1.0), (3.0, 0.7), (5.0, 0.7), (5.2, 1.3), (7.0, 1.3),
            (7.2, 1.0), (8.0, 1.0))


def lighting_gain(t: float) -> float:
    """Image gain at time t: lights dim to 70 %, then a bright flash to 130 %."""
    times, gains = zip(*LIGHTING, strict=True)
    return float(np.interp(t, times, gains))


def lighting_change() -> tuple[list[Frame], dict[str, Any]]:
    """Record a slow turn at goal F while the light dims to -30 % and jumps to +30 %."""
    world = _lab()
    renderer = _renderer(world, seed=14)
    gx, gy = world.goals["F"]
    frames = []
    for i in range(int(LIGHTING[-1][0] * FRAME_RATE)):
        t = i / FRAME_RATE
        pose = (gx, gy, -1.0 + 0.1 * t)
        frames.append(_frame(renderer, pose, t, gain=lighting_gain(t), velocity=(0.0, 0.1)))
    return frames, {"gain": [list(p) for p in LIGHTING], "pose_start": [gx, gy, -1.0]}


def catadioptric_ring() -> tuple[list[Frame], dict[str, Any]]:
    """Raw catadioptric (donut) images, 480 x 480, driving past the landmarks."""
    from anglenav_ros.vision.camera import CatadioptricCamera

    camera = CatadioptricCamera(cx=240.0, cy=240.0, r_inner=60.0, r_outer=230.0,
                                image_width=480, image_height=480)
    world = _lab()
    renderer = _renderer(world, seed=15, camera=camera)
    frames = []
    x, y, yaw = 3.0, 2.0, 0.4
    for i in range(30):
        t = i / FRAME_RATE
        frames.append(_frame(renderer, (x, y, yaw), t, velocity=(0.3, 0.05)))
        x += 0.3 * math.cos(yaw) / FRAME_RATE
        y += 0.3 * math.sin(yaw) / FRAME_RATE
        yaw += 0.05 / FRAME_RATE
    return frames, {"camera": camera_config(camera)}


CORRUPTIONS = {3: "truncated", 6: "random_bytes", 9: "empty", 12: "bad_format",
               15: "wrong_size", 16: "truncated"}


def corrupt_frames() -> tuple[list[Frame], dict[str, Any]]:
    """Twenty still frames at goal B; six of them damaged (kinds in custom_data)."""
    world = _lab()
    renderer = _renderer(world, seed=16)
    gx, gy = world.goals["B"]
    rng = np.random.default_rng(16)
    frames = [_frame(renderer, (gx, gy, 2.5), i / FRAME_RATE) for i in range(20)]
    for index, kind in CORRUPTIONS.items():
        frame = frames[index]
        if kind == "truncated":
            frame.data = frame.data[: len(frame.data) * 2 // 5]
        elif kind == "random_bytes":
            frame.data = rng.integers(0, 256, 4000, dtype=np.uint8).tobytes()
        elif kind == "empty":
            frame.data = b""
        elif kind == "bad_format":
            frame.format = "bgr8; tiff compressed bgr8"
            frame.data = b"II*\x00" + frame.data[4:200]
        elif kind == "wrong_size":
            small = renderer.render(gx, gy, 2.5, t=frame.t).image[::2, ::2]
            frame.data = encode_jpeg(np.ascontiguousarray(small))
    return frames, {"corrupt": {str(k): v for k, v in CORRUPTIONS.items()}}


SCENARIOS: dict[str, tuple[Callable[[], tuple[list[Frame], dict[str, Any]]], str]] = {
    "still_views": (still_views, still_views.__doc__ or ""),
    "homing_run": (homing_run, homing_run.__doc__ or ""),
    "occluded_landmark": (occluded_landmark, occluded_landmark.__doc__ or ""),
    "lighting_change": (lighting_change, lighting_change.__doc__ or ""),
    "catadioptric_ring": (catadioptric_ring, catadioptric_ring.__doc__ or ""),
    "corrupt_frames": (corrupt_frames, corrupt_frames.__doc__ or ""),
}


# --------------------------------------------------------------------------- writing


def _messages(frames: list[Frame], ids: tuple[str, ...],
              frame_id: str) -> Iterator[tuple[str, Any, int]]:
    from geometry_msgs.msg import Quaternion
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import CompressedImage, JointState

    for frame in frames:
        t_ns = T0_NS + int(round(frame.t * 1e9))
        sec, nanosec = divmod(t_ns, 1_000_000_000)
        image = CompressedImage(format=frame.format, data=frame.data)
        image.header.stamp.sec, image.header.stamp.nanosec = sec, nanosec
        image.header.frame_id = frame_id
        odom = Odometry()
        odom.header.stamp = image.header.stamp
        odom.header.frame_id = "odom"
        odom.child_frame_id = "base_link"
        x, y, yaw = frame.pose
        odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
        odom.pose.pose.orientation = Quaternion(z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        odom.twist.twist.linear.x, odom.twist.twist.angular.z = frame.velocity
        truth = JointState(name=list(ids), position=[frame.truth[i][0] for i in ids],
                           effort=[frame.truth[i][1] for i in ids])
        truth.header.stamp = image.header.stamp
        truth.header.frame_id = frame_id
        yield IMAGE_TOPIC, image, t_ns
        yield ODOM_TOPIC, odom, t_ns
        yield TRUTH_TOPIC, truth, t_ns


def write_bag(path: Path, name: str, frames: list[Frame], details: dict[str, Any],
              camera: dict[str, Any], description: str) -> None:
    """Write one scenario's frames as a rosbag2 MCAP directory (atomically: tmp + rename)."""
    from rclpy.qos import qos_profile_sensor_data

    from anglenav_ros.bagio.bag import BagWriter
    from anglenav_ros.sim.world import load_lab_world

    ids = load_lab_world("lab").landmark_ids
    staging = path.with_name(f".{path.name}.partial")
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir(parents=True)
    tmp = staging / path.name
    with BagWriter(tmp) as bag:
        bag.add_topic(IMAGE_TOPIC, "sensor_msgs/msg/CompressedImage", qos=qos_profile_sensor_data)
        bag.add_topic(ODOM_TOPIC, "nav_msgs/msg/Odometry")
        bag.add_topic(TRUTH_TOPIC, "sensor_msgs/msg/JointState")
        bag.set_custom_data("scenario", name)
        bag.set_custom_data("description", " ".join(description.split()))
        bag.set_custom_data("camera", json.dumps(camera, sort_keys=True))
        bag.set_custom_data("landmarks", json.dumps(list(ids)))
        bag.set_custom_data("scene", "lab")
        bag.set_custom_data("frames", str(len(frames)))
        bag.set_custom_data("details", json.dumps(details, sort_keys=True))
        bag.set_custom_data("generator", "python -m anglenav_ros.bagio.fixtures")
        for topic, msg, t_ns in _messages(frames, ids, "camera"):
            bag.write(topic, msg, t_ns)
    if path.exists():
        shutil.rmtree(path)
    tmp.rename(path)
    staging.rmdir()


def generate(out: Path, names: list[str], progress: bool = True) -> dict[str, Any]:
    """Generate the named scenarios into ``out``; return {name: {frames, bytes}}."""
    from anglenav_ros.common.progress import Progress

    out.mkdir(parents=True, exist_ok=True)
    report: dict[str, Any] = {}
    with Progress(len(names), "bags", enabled=progress) as bar:
        for name in names:
            builder, description = SCENARIOS[name]
            frames, details = builder()
            camera = details.get("camera", camera_config(None))
            write_bag(out / name, name, frames, details, camera, description)
            size = sum(f.stat().st_size for f in (out / name).iterdir())
            report[name] = {"frames": len(frames), "bytes": size}
            bar.advance()
    return report


def evaluate_tracker(path: Path) -> dict[str, Any]:
    """Run the tracker core over a bag's images against its ground truth; return figures.

    Errors (deg) over landmarks with >= 50 % of their silhouette in view; ``missed``
    counts those not detected, ``ghosts`` detections of landmarks under 2 % visible,
    ``bad_frames`` images the decoder or tracker refused (ImageError).
    """
    from anglenav_ros.bagio import bag
    from anglenav_ros.common.errors import ImageError
    from anglenav_ros.vision.image_codec import decode_compressed
    from anglenav_ros.vision.tracker import BlobTracker, TrackerConfig, default_config_path

    info = bag.bag_info(path)
    config = TrackerConfig.from_yaml(default_config_path()).to_dict()
    config["camera"] = json.loads(info.custom_data["camera"])
    tracker = BlobTracker(TrackerConfig.from_dict(config, str(path)))
    truth = {t: m for _, m, t in bag.read_bag(path, [TRUTH_TOPIC])}
    errors: list[float] = []
    per_frame: list[tuple[float, float]] = []  # (s from the bag start, worst error deg)
    missed = ghosts = bad = frames = 0
    for _, msg, t_ns in bag.read_bag(path, [IMAGE_TOPIC]):
        frames += 1
        try:
            found = tracker.process(decode_compressed(msg.format, bytes(msg.data)), t_ns / 1e9)
        except ImageError:
            bad += 1
            continue
        expected = truth[t_ns]
        before = len(errors)
        for ident, bearing, visible in zip(expected.name, expected.position, expected.effort,
                                           strict=True):
            if visible >= 0.5 and ident in found:
                errors.append(abs(math.remainder(found[ident].bearing - bearing, 2 * math.pi)))
            elif visible >= 0.5:
                missed += 1
            elif visible < HIDDEN_FRACTION and ident in found:
                ghosts += 1
        if len(errors) > before:
            per_frame.append(((t_ns - T0_NS) / 1e9, math.degrees(max(errors[before:]))))
    deg = np.degrees(np.asarray(errors)) if errors else np.zeros(1)
    return {"frames": frames, "bad_frames": bad, "bearings": len(errors), "missed": missed,
            "ghosts": ghosts, "median_deg": round(float(np.median(deg)), 4),
            "p99_deg": round(float(np.percentile(deg, 99)), 4),
            "max_deg": round(float(deg.max()), 4), "per_frame": per_frame}


def plot_evaluation(results: dict[str, dict[str, Any]], out: Path) -> None:
    """Plot the worst bearing error per frame of each bag with the tracker's targets."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 1, figsize=(8, 1.6 * len(results) + 0.6),
                             sharey=True, squeeze=False)
    for ax, (name, result) in zip(axes[:, 0], results.items(), strict=True):
        t, err = zip(*result["per_frame"], strict=True) if result["per_frame"] else ((), ())
        ax.semilogy(t, err, ".", ms=4, label="worst landmark in the frame")
        ax.axhline(0.05, color="tab:green", lw=0.8, label="median target 0.05 deg")
        ax.axhline(0.3, color="tab:red", lw=0.8, label="p99 target 0.3 deg")
        ax.set_title(f"{name}: median {result['median_deg']:.3f} deg, p99 "
                     f"{result['p99_deg']:.3f} deg, missed {result['missed']}, "
                     f"ghosts {result['ghosts']}, bad frames {result['bad_frames']}",
                     fontsize=8)
        ax.set_ylabel("deg", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=6, loc="upper right")
    axes[-1, 0].set_xlabel("bag time (s)", fontsize=8)
    fig.suptitle("Tracker bearing error on the replay bags (vs ground truth)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Regenerate the bags (or --evaluate the tracker on them); print a JSON report."""
    parser = argparse.ArgumentParser(
        prog="python -m anglenav_ros.bagio.fixtures", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("bags"), help="output directory")
    parser.add_argument("--only", nargs="+", choices=sorted(SCENARIOS), default=None,
                        help="generate only these bags")
    parser.add_argument("--evaluate", action="store_true",
                        help="do not write: run the tracker core over the bags in --out "
                             "against their ground truth and print error figures")
    parser.add_argument("--plot", type=Path, default=None, metavar="PNG",
                        help="with --evaluate: plot the error per frame to this PNG")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    names = args.only or list(SCENARIOS)
    if args.evaluate:
        results = {name: evaluate_tracker(args.out / name) for name in names}
        if args.plot is not None:
            plot_evaluation(results, args.plot)
        print(json.dumps({name: {k: v for k, v in r.items() if k != "per_frame"}
                          for name, r in results.items()}, indent=2))
        return 0
    report = generate(args.out, names, progress=not args.quiet)
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
