"""Simulation, ROS-free: the scene, the renderer, base kinematics, episodes, the experiment."""

from __future__ import annotations

from anglenav_ros.sim.episode import (
    STATE_CODES,
    EpisodeConfig,
    EpisodeResult,
    Sensor,
    TrackerSensor,
    TruthSensor,
    make_tracker,
    run_episode,
)
from anglenav_ros.sim.experiment import (
    PAPER_TABLE2,
    TABLE2_ORDER,
    ExperimentSettings,
    markdown_report,
    run_experiment,
    sample_starts,
    summarise_goal,
)
from anglenav_ros.sim.kinematics import (
    BaseVelocity,
    LimitsLike,
    Pose2D,
    UnicycleBase,
    integrate,
)
from anglenav_ros.sim.render import (
    Effects,
    LandmarkTruth,
    PanoramaGeometry,
    RenderedFrame,
    Renderer,
    wrap_to_pi,
)
from anglenav_ros.sim.world import (
    COLOURS,
    Cylinder,
    Occluder,
    Room,
    World,
    load_lab_world,
    parse_colour,
    parse_pose,
    scene_path,
)

__all__ = [
    "BaseVelocity",
    "COLOURS",
    "Cylinder",
    "Effects",
    "EpisodeConfig",
    "EpisodeResult",
    "ExperimentSettings",
    "LandmarkTruth",
    "LimitsLike",
    "Occluder",
    "PAPER_TABLE2",
    "PanoramaGeometry",
    "Pose2D",
    "RenderedFrame",
    "Renderer",
    "Room",
    "STATE_CODES",
    "Sensor",
    "TABLE2_ORDER",
    "TrackerSensor",
    "TruthSensor",
    "UnicycleBase",
    "World",
    "integrate",
    "load_lab_world",
    "make_tracker",
    "markdown_report",
    "parse_colour",
    "parse_pose",
    "run_episode",
    "run_experiment",
    "sample_starts",
    "scene_path",
    "summarise_goal",
    "wrap_to_pi",
]
