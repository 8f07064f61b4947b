r"""Tracker colour models for a scene's landmarks, learned from rendered views of each.

``calibrate`` learns from one image with hand-drawn regions; a building's landmarks are
never all in one view.  Here each landmark is rendered from up to eight places around
it, about ``distance`` m away, that see it whole (no wall, no other cylinder in front),
with the renderer's camera effects; the pixels of its central columns in the tracker's
horizon band train its model exactly as ``calibrate`` does
(:func:`~anglenav_ros.vision.colour.learn_colour_model`).  The other settings come from a
base tracker config.

    python -m anglenav_ros.sim.scene_colours --scene config/building.yaml --out \
        config/tracker_building.yaml
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from anglenav_ros.common.errors import AnglenavError, ConfigError
from anglenav_ros.sim.render import Effects, Renderer
from anglenav_ros.sim.world import World, scene_path
from anglenav_ros.vision.colour import learn_colour_model
from anglenav_ros.vision.tracker import BlobTracker, TrackerConfig

__all__ = ["learn_scene_colours", "main"]


def learn_scene_colours(world: World, base: TrackerConfig, distance: float = 2.0,
                        views: int = 8, seed: int = 0) -> TrackerConfig:
    """Return ``base`` with one colour model per landmark of ``world``, in its order."""
    camera = base.camera
    renderer = Renderer(world, camera=camera, effects=Effects(), seed=seed)
    w, h = renderer.width, renderer.height
    half_band = max(2, int(round(base.detection.band_half_height * h)))
    rows = slice(h // 2 - half_band, h // 2 + half_band)
    models = []
    for lm in world.landmarks:
        pixels: list[np.ndarray] = []
        for k in range(32):
            if len(pixels) >= views:
                break
            a = 2.0 * math.pi * k / 32
            x, y = lm.x + distance * math.cos(a), lm.y + distance * math.sin(a)
            if world.collides(x, y) or not world.line_of_sight(x, y, lm.x, lm.y):
                continue
            frame = renderer.render(x, y, a + math.pi * 0.5, t=float(k))
            truth = frame.truth[lm.ident]
            if truth.visible_fraction < 0.99:
                continue
            u = (math.pi - truth.bearing) / (2.0 * math.pi) * w - 0.5
            half = 0.5 * truth.angular_radius / (2.0 * math.pi) * w  # central half
            cols = np.arange(int(math.ceil(u - half)), int(math.floor(u + half)) + 1) % w
            pixels.append(frame.image[rows][:, cols].reshape(-1, 3))
        if not pixels:
            raise ConfigError(f"{world.source}: no place {distance} m from {lm.ident} sees it "
                              "whole")
        models.append(learn_colour_model(lm.ident, np.concatenate(pixels)))
    config = replace(base, landmark_ids=world.landmark_ids, models=tuple(models))
    return TrackerConfig.from_dict(config.to_dict(), "learned config")


def _check(world: World, config: TrackerConfig) -> dict[str, int]:
    """Frames (of 20 random free places per landmark that see it whole) it was found in."""
    rng = np.random.default_rng(1)
    renderer = Renderer(world, camera=config.camera, effects=Effects(), seed=2)
    found: dict[str, int] = {}
    room = world.room
    for lm in world.landmarks:
        hits = tries = 0
        while tries < 20:
            x, y = rng.uniform(room.x_min, room.x_max), rng.uniform(room.y_min, room.y_max)
            if world.collides(x, y) or math.hypot(x - lm.x, y - lm.y) > 8.0:
                continue
            frame = renderer.render(x, y, float(rng.uniform(-math.pi, math.pi)))
            if frame.truth[lm.ident].visible_fraction < 0.99:
                continue
            tries += 1
            hits += lm.ident in BlobTracker(config).process(frame.image)
        found[lm.ident] = hits
    return found


def main(argv: list[str] | None = None) -> int:
    """Learn the models, check them on random views, write the tracker YAML."""
    p = argparse.ArgumentParser(prog="python -m anglenav_ros.sim.scene_colours",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", default=str(scene_path("building")), help="scene YAML")
    p.add_argument("--base", default=str(scene_path("tracker")),
                   help="tracker YAML to take the camera and settings from")
    p.add_argument("--out", required=True, help="tracker YAML to write")
    p.add_argument("--distance", type=float, default=2.0, help="m from each landmark")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        world = World.from_yaml(args.scene)
        config = learn_scene_colours(world, TrackerConfig.from_yaml(args.base), args.distance)
        found = _check(world, config)
        out = Path(args.out)
        config.to_yaml(out)
        text = out.read_text(encoding="utf-8").split("\n", 1)[1]
        out.write_text(f"# Colour models of the landmarks of {Path(args.scene).name}, learned "
                       "from rendered views by\n#   python -m anglenav_ros.sim.scene_colours "
                       f"--scene {args.scene} --out {args.out}\n" + text, encoding="utf-8")
    except (AnglenavError, OSError) as exc:
        print(f"scene_colours: {exc}", file=sys.stderr)
        return 1
    print("found in views that see the landmark whole (of 20):", found)
    return 0


if __name__ == "__main__":
    sys.exit(main())
