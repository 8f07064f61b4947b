"""``bench delivery``: raw frames over DDS to the real tracker node, with and without the profile.

For each image size and each profile mode, the ``tracker`` executable is started as a
process (the packaged config, the camera size set to the frames'), and a publisher
process (the same Fast DDS environment: a process reads it when it starts) sends
rendered lab panoramas as raw bgr8 sensor_msgs/Image at ``--rate`` Hz, best effort, and
collects the bearings the tracker publishes for each.  Figures: the share of frames
that came back as bearings (a frame lost on the way, or dropped by a tracker that
cannot keep up, has none) and the latency from publishing an image to receiving its
bearings (one process's clock; median and p99), and the frames the tracker itself
counted as missing (its diagnostics: ``frames_missing`` from the gaps in the stamps,
``lost_by_middleware`` from the rmw's message-lost events) against those that truly
never came back.  The mode ``none`` is rmw_fastrtps's
default (512 KB shared-memory segment), the in-run baseline; ``profile`` is
config/fastdds_large_images.xml.

    python -m anglenav_ros bench delivery --frames 150 --json delivery.json
"""

from __future__ import annotations

import argparse
import array
import json
import math
import os
import subprocess
import sys
import time
from typing import Any

import numpy as np

from anglenav_ros.common.dds_profile import (
    PROFILE_CHOICE_VAR,
    PROFILE_VARS,
    apply_large_image_profile,
)

MODES = ("none", "profile")


def _env(mode: str) -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    for name in PROFILE_VARS:
        env.pop(name, None)
    if mode == "none":
        env[PROFILE_CHOICE_VAR] = "none"
    else:
        env.pop(PROFILE_CHOICE_VAR, None)
        if apply_large_image_profile(env) is None:
            raise SystemExit("bench delivery: the packaged Fast DDS profile is not found")
    return env


def _frames(width: int, height: int, count: int) -> list[bytes]:
    """``count`` rendered lab panoramas (a slow turn at goal C) as bgr8 bytes."""
    from anglenav_ros.sim.render import Renderer
    from anglenav_ros.sim.world import load_lab_world
    from anglenav_ros.vision.camera import CylindricalCamera

    world = load_lab_world()
    renderer = Renderer(world, CylindricalCamera(width, height), seed=3)
    x, y = world.goals["C"]
    return [renderer.render(x, y, 0.8 + 0.01 * k, 0.1 * k).image.tobytes()
            for k in range(count)]


def publish_and_collect(width: int, height: int, frames: int, rate: float,
                        timeout: float) -> dict[str, Any]:
    """The publisher side (run in its own process): send, collect, return the figures."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image, JointState

    images = _frames(width, height, 8)
    rclpy.init()
    node = rclpy.create_node("delivery_bench_camera")
    publisher = node.create_publisher(Image, "image", qos_profile_sensor_data)
    sent: dict[int, float] = {}
    back: dict[int, float] = {}

    def on_bearings(msg: JointState) -> None:
        back.setdefault(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
                        time.monotonic())

    node.create_subscription(JointState, "bearings", on_bearings, 100)
    seen_by_tracker: dict[str, str] = {}

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.endswith(": image input"):
                seen_by_tracker.update({v.key: v.value for v in status.values})

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)

    def spin_for(seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            rclpy.spin_once(node, timeout_sec=max(0.0, min(0.005, end - time.monotonic())))
            if time.monotonic() >= end:
                return

    def send(k: int, base_ns: int) -> int:
        stamp = base_ns + int(round(k * 1e9 / rate))
        msg = Image(height=height, width=width, encoding="bgr8", is_bigendian=0,
                    step=3 * width)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.header.frame_id = "camera"
        data = array.array("B")
        data.frombytes(images[k % len(images)])
        msg.data = data
        sent[stamp] = time.monotonic()
        publisher.publish(msg)
        return stamp

    try:
        deadline = time.monotonic() + timeout
        while publisher.get_subscription_count() == 0 or node.count_publishers("bearings") == 0:
            if time.monotonic() > deadline:
                raise RuntimeError("the tracker did not subscribe in time")
            spin_for(0.05)
        warm = 0  # until one frame has come back: discovery of bearings done
        while not back:
            if time.monotonic() > deadline:
                raise RuntimeError("no bearings from the tracker during warm-up")
            send(warm, 1_000_000_000)
            warm += 1
            spin_for(0.2)
        sent.clear()
        back.clear()
        spin_for(1.2)  # a diagnostics period: the counts before the run
        before = {k: int(seen_by_tracker.get(k, "0"))
                  for k in ("frames_missing", "lost_by_middleware")}
        start = time.monotonic()
        for k in range(frames):  # stamps go on from the warm-up's: no gap in between
            send(warm + k, 1_000_000_000)
            spin_for(max(0.0, start + (k + 1) / rate - time.monotonic()))
        spin_for(1.5)  # the last frames' bearings, and a diagnostics period
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    latencies = np.array([1e3 * (back[s] - t) for s, t in sent.items() if s in back])
    received = len(latencies)
    gaps = _longest_gap(sorted(sent), set(back), rate)
    return {"width": width, "height": height, "rate_hz": rate, "sent": len(sent),
            "received": received, "received_pct": 100.0 * received / max(len(sent), 1),
            "longest_gap_s": gaps,
            "tracker_counted_missing": int(seen_by_tracker.get("frames_missing", "0"))
            - before["frames_missing"],
            "tracker_lost_by_middleware": int(seen_by_tracker.get("lost_by_middleware", "0"))
            - before["lost_by_middleware"],
            "latency_median_ms": float(np.median(latencies)) if received else math.nan,
            "latency_p99_ms": float(np.percentile(latencies, 99)) if received else math.nan}


def _longest_gap(stamps: list[int], got: set[int], rate: float) -> float:
    """Longest run of frames without bearings, in seconds of the camera's stream."""
    longest = run = 0
    for stamp in stamps:
        run = 0 if stamp in got else run + 1
        longest = max(longest, run)
    return longest / rate


def _one(width: int, height: int, mode: str, args: argparse.Namespace) -> dict[str, Any]:
    env = _env(mode)
    tracker = subprocess.Popen(
        [sys.executable, "-m", "anglenav_ros", "tracker", "--ros-args",
         "-p", f"camera.width:={width}", "-p", f"camera.height:={height}",
         "-p", f"expected_rate:={args.rate}", "--log-level", "warn"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        child = subprocess.run(
            [sys.executable, "-m", "anglenav_ros.benchmarks.delivery", "--child",
             f"{width}x{height}", "--frames", str(args.frames), "--rate", str(args.rate)],
            env=env, capture_output=True, text=True, timeout=args.frames / args.rate + 90)
    finally:
        tracker.terminate()
        try:
            tracker.wait(10)
        except subprocess.TimeoutExpired:
            tracker.kill()
            tracker.wait(5)
    lines = [line for line in child.stdout.splitlines() if line.startswith("{")]
    if child.returncode != 0 or not lines:
        raise SystemExit(f"bench delivery: the publisher failed ({width}x{height}, {mode}):\n"
                         f"{child.stdout}{child.stderr}")
    result: dict[str, Any] = json.loads(lines[-1])
    result["profile"] = mode
    return result


def _size(text: str) -> tuple[int, int]:
    width, _, height = text.lower().partition("x")
    return int(width), int(height)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print figures; write JSON with ``--json``."""
    p = argparse.ArgumentParser(prog="anglenav_ros bench delivery", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--frames", type=int, default=150, help="frames per size and mode")
    p.add_argument("--rate", type=float, default=30.0, help="frames per second")
    p.add_argument("--sizes", default="1024x256,2048x512", help="comma-separated WxH")
    p.add_argument("--modes", default=",".join(MODES),
                   help="comma-separated: none (rmw default), profile (packaged)")
    p.add_argument("--json", default=None, metavar="OUT")
    p.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    if args.child:
        width, height = _size(args.child)
        print(json.dumps(publish_and_collect(width, height, args.frames, args.rate, 60.0)))
        return 0
    if not os.environ.get("ROS_DOMAIN_ID"):
        print("bench delivery: set ROS_DOMAIN_ID (a domain of its own)", file=sys.stderr)
        return 2
    results = []
    print(f"raw bgr8 frames at {args.rate:g} Hz to the tracker node, {args.frames} per run "
          f"(ROS_AUTOMATIC_DISCOVERY_RANGE="
          f"{os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')})")
    print(f"{'size':>10} {'profile':>8} {'received':>9} {'longest gap':>12} "
          f"{'image->bearings median':>23} {'p99':>9}   lost / tracker saw: gaps, rmw")
    for size in args.sizes.split(","):
        width, height = _size(size)
        for mode in args.modes.split(","):
            r = _one(width, height, mode.strip(), args)
            results.append(r)
            print(f"{width:>5}x{height:<4} {mode:>8} {r['received_pct']:>8.1f}% "
                  f"{r['longest_gap_s']:>10.2f} s {r['latency_median_ms']:>20.1f} ms "
                  f"{r['latency_p99_ms']:>6.1f} ms {r['sent'] - r['received']:>6d} / "
                  f"{r['tracker_counted_missing']:d}, {r['tracker_lost_by_middleware']:d}",
                  flush=True)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"frames": args.frames, "rate_hz": args.rate, "runs": results}, f,
                      indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
