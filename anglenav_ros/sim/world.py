"""Simulated world: a textured room, cylinder landmarks, distractors and a walking occluder.

The default scene (``config/lab.yaml``) is the paper's laboratory (Sec. V, Fig. 8) made
concrete: a 12 m x 8 m room, three coloured cylinders L1/L2/L3 and the six marked goals
A-F.  A scene may also hold interior walls (floor-to-ceiling segments with doorways left
as gaps, ``config/building.yaml``): they hide what is behind them from the camera and
the range sensor and stop the robot.  Everything is plain data (frozen dataclasses) read
from YAML; the renderer in :mod:`anglenav_ros.sim.render` draws it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from anglenav_ros.common.config_files import read_yaml
from anglenav_ros.common.errors import ConfigError
from anglenav_ros.common.share_paths import share_path
from anglenav_ros.nav.angles import wrap_to_pi
from anglenav_ros.nav.geometry import circumcircle

__all__ = [
    "walls_hit",
    "COLOURS",
    "Cylinder",
    "Occluder",
    "Room",
    "Wall",
    "World",
    "load_lab_world",
    "parse_colour",
    "parse_pose",
    "scene_path",
]

#: Named colours (BGR, uint8 range) accepted wherever a scene file gives a colour.
COLOURS: dict[str, tuple[int, int, int]] = {
    "red": (40, 30, 200),
    "green": (60, 170, 40),
    "blue": (190, 80, 20),
    "yellow": (30, 200, 220),
    "orange": (20, 110, 230),
    "magenta": (170, 40, 190),
    "cyan": (200, 190, 30),
    "white": (235, 235, 235),
    "grey": (128, 128, 128),
    "black": (25, 25, 25),
    "brown": (40, 70, 110),
}


def parse_colour(value: object, where: str) -> tuple[int, int, int]:
    """Return a BGR colour from a name (``"red"``), ``[b, g, r]`` list or ``"#rrggbb"``."""
    if isinstance(value, str):
        name = value.strip().lower()
        if name in COLOURS:
            return COLOURS[name]
        if name.startswith("#") and len(name) == 7:
            try:
                r, g, b = (int(name[i:i + 2], 16) for i in (1, 3, 5))
            except ValueError:
                pass
            else:
                return (b, g, r)
        raise ConfigError(f"{where}: unknown colour {value!r} (a name of {sorted(COLOURS)}, "
                          "'#rrggbb' or [b, g, r])")
    if isinstance(value, Sequence) and len(value) == 3:
        try:
            bgr = tuple(int(c) for c in value)
        except (TypeError, ValueError):
            bgr = ()
        if len(bgr) == 3 and all(0 <= c <= 255 for c in bgr):
            return (bgr[0], bgr[1], bgr[2])
    raise ConfigError(f"{where}: colour must be a name, '#rrggbb' or [b, g, r] in 0..255, "
                      f"got {value!r}")


def _number(data: Mapping[str, Any], key: str, where: str, default: float | None = None,
            minimum: float | None = None, positive: bool = False) -> float:
    if key not in data:
        if default is None:
            raise ConfigError(f"{where}: missing required key {key!r}")
        return float(default)
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where}.{key}: expected a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ConfigError(f"{where}.{key}: must be finite, got {value!r}")
    if positive and number <= 0.0:
        raise ConfigError(f"{where}.{key}: must be > 0, got {value!r}")
    if minimum is not None and number < minimum:
        raise ConfigError(f"{where}.{key}: must be >= {minimum}, got {value!r}")
    return number


def _mapping(value: object, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
    return value


def _list(value: object, where: str) -> list[Any]:
    if value is None:
        return []
    if not isinstance(value, list):
        raise ConfigError(f"{where}: expected a list, got {type(value).__name__}")
    return value


def parse_pose(value: object, where: str = "pose",
               goals: Mapping[str, tuple[float, float]] | None = None,
               default_yaw: float = 0.0) -> tuple[float, float, float]:
    """Return ``(x, y, yaw)`` from a goal name (``"A"``), ``"x,y[,yaw]"`` or a sequence.

    Yaw is in radians.  Goal names are looked up (case-insensitively) in ``goals``.
    """
    if isinstance(value, str):
        text = value.strip()
        if goals is not None:
            for name, (gx, gy) in goals.items():
                if name.lower() == text.lower():
                    return (float(gx), float(gy), float(default_yaw))
        parts = [p for p in text.replace(" ", "").split(",") if p]
        try:
            numbers = [float(p) for p in parts]
        except ValueError:
            numbers = []
        known = f" or one of {sorted(goals)}" if goals else ""
        if len(numbers) not in (2, 3):
            raise ConfigError(f"{where}: expected 'x,y[,yaw]'{known}, got {value!r}")
        value = numbers
    if isinstance(value, Sequence) and len(value) in (2, 3):
        try:
            numbers = [float(v) for v in value]
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{where}: pose values must be numbers, got {value!r}") from exc
        if not all(math.isfinite(v) for v in numbers):
            raise ConfigError(f"{where}: pose values must be finite, got {value!r}")
        yaw = numbers[2] if len(numbers) == 3 else default_yaw
        return (numbers[0], numbers[1], float(yaw))
    raise ConfigError(f"{where}: expected 'x,y[,yaw]' or [x, y(, yaw)], got {value!r}")


@dataclass(frozen=True)
class Cylinder:
    """An upright cylinder standing on the floor: a landmark or a distractor.

    ``ident`` is the landmark id (``"L1"``) for landmarks and a free name otherwise.
    """

    ident: str
    x: float
    y: float
    radius: float
    height: float
    colour: tuple[int, int, int]
    base: float = 0.0

    @classmethod
    def from_dict(cls, data: object, where: str, default_id: str) -> Cylinder:
        """Build from a scene-file mapping (id, colour, x, y, radius, height[, base])."""
        item = _mapping(data, where)
        ident = str(item.get("id", default_id))
        if not ident:
            raise ConfigError(f"{where}.id: must not be empty")
        return cls(ident=ident,
                   x=_number(item, "x", where), y=_number(item, "y", where),
                   radius=_number(item, "radius", where, 0.15, positive=True),
                   height=_number(item, "height", where, 1.5, positive=True),
                   colour=parse_colour(item.get("colour", item.get("color", "grey")),
                                       f"{where}.colour"),
                   base=_number(item, "base", where, 0.0, minimum=0.0))


@dataclass(frozen=True)
class Occluder:
    """A person walking back and forth along a polyline at constant speed.

    Drawn as two stacked cylinders (trousers below ``waist``, shirt above).
    """

    ident: str
    waypoints: tuple[tuple[float, float], ...]
    speed: float = 0.8
    radius: float = 0.22
    height: float = 1.75
    waist: float = 0.9
    shirt: tuple[int, int, int] = (90, 60, 50)
    trousers: tuple[int, int, int] = (50, 40, 40)
    phase: float = 0.0

    @classmethod
    def from_dict(cls, data: object, where: str, default_id: str) -> Occluder:
        """Build from a scene-file mapping (waypoints, speed, radius, height, colours)."""
        item = _mapping(data, where)
        points = _list(item.get("waypoints"), f"{where}.waypoints")
        if len(points) < 2:
            raise ConfigError(f"{where}.waypoints: need at least two [x, y] points")
        waypoints = []
        for i, p in enumerate(points):
            if (not isinstance(p, Sequence) or len(p) != 2
                    or not all(isinstance(c, (int, float)) for c in p)):
                raise ConfigError(f"{where}.waypoints[{i}]: expected [x, y], got {p!r}")
            waypoints.append((float(p[0]), float(p[1])))
        return cls(ident=str(item.get("id", default_id)), waypoints=tuple(waypoints),
                   speed=_number(item, "speed", where, 0.8, positive=True),
                   radius=_number(item, "radius", where, 0.22, positive=True),
                   height=_number(item, "height", where, 1.75, positive=True),
                   waist=_number(item, "waist", where, 0.9, positive=True),
                   shirt=parse_colour(item.get("shirt", [90, 60, 50]), f"{where}.shirt"),
                   trousers=parse_colour(item.get("trousers", [50, 40, 40]),
                                         f"{where}.trousers"),
                   phase=_number(item, "phase", where, 0.0, minimum=0.0))

    def position(self, t: float) -> tuple[float, float]:
        """Return the person's (x, y) at time ``t`` s (walks the polyline there and back)."""
        pts = np.asarray(self.waypoints, dtype=float)
        seg = np.hypot(*np.diff(pts, axis=0).T)
        total = float(seg.sum())
        if total <= 0.0:
            return (float(pts[0, 0]), float(pts[0, 1]))
        s = (self.phase + self.speed * max(t, 0.0)) % (2.0 * total)
        if s > total:
            s = 2.0 * total - s
        cumulative = np.concatenate([[0.0], np.cumsum(seg)])
        i = min(int(np.searchsorted(cumulative, s, side="right")) - 1, len(seg) - 1)
        f = (s - cumulative[i]) / seg[i] if seg[i] > 0 else 0.0
        p = pts[i] + f * (pts[i + 1] - pts[i])
        return (float(p[0]), float(p[1]))

    def cylinders(self, t: float) -> tuple[Cylinder, Cylinder]:
        """Return the two cylinders (legs, torso) that draw the person at time ``t``."""
        x, y = self.position(t)
        legs = Cylinder(f"{self.ident}/legs", x, y, self.radius * 0.8, self.waist,
                        self.trousers)
        torso = Cylinder(f"{self.ident}/torso", x, y, self.radius, self.height - self.waist,
                         self.shirt, base=self.waist)
        return legs, torso


@dataclass(frozen=True)
class Room:
    """An axis-aligned box room: walls, floor and ceiling, with a texture seed."""

    x_min: float = 0.0
    x_max: float = 12.0
    y_min: float = 0.0
    y_max: float = 8.0
    height: float = 3.0
    wall_colour: tuple[int, int, int] = (185, 195, 200)
    floor_colour: tuple[int, int, int] = (95, 110, 125)
    ceiling_colour: tuple[int, int, int] = (225, 225, 225)
    texture_seed: int = 7

    @classmethod
    def from_dict(cls, data: object, where: str = "room") -> Room:
        """Build from the scene file's ``room`` mapping."""
        item = _mapping(data, where)
        room = cls(x_min=_number(item, "x_min", where, 0.0),
                   x_max=_number(item, "x_max", where, 12.0),
                   y_min=_number(item, "y_min", where, 0.0),
                   y_max=_number(item, "y_max", where, 8.0),
                   height=_number(item, "height", where, 3.0, positive=True),
                   wall_colour=parse_colour(item.get("wall_colour", [185, 195, 200]),
                                            f"{where}.wall_colour"),
                   floor_colour=parse_colour(item.get("floor_colour", [95, 110, 125]),
                                             f"{where}.floor_colour"),
                   ceiling_colour=parse_colour(item.get("ceiling_colour", [225, 225, 225]),
                                               f"{where}.ceiling_colour"),
                   texture_seed=int(_number(item, "texture_seed", where, 7)))
        if room.x_max - room.x_min < 1.0 or room.y_max - room.y_min < 1.0:
            raise ConfigError(f"{where}: room must be at least 1 m x 1 m, got "
                              f"x [{room.x_min}, {room.x_max}], y [{room.y_min}, {room.y_max}]")
        return room

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Return whether (x, y) lies inside the room, ``margin`` metres from every wall."""
        return (self.x_min + margin <= x <= self.x_max - margin
                and self.y_min + margin <= y <= self.y_max - margin)


@dataclass(frozen=True)
class Wall:
    """An interior wall: a floor-to-ceiling segment (x0, y0)-(x1, y1), ``thickness`` m thick.

    The camera and range sensor see its centre line; the robot keeps ``thickness / 2``
    off it.  Doorways are the gaps between walls.
    """

    x0: float
    y0: float
    x1: float
    y1: float
    thickness: float = 0.1

    @classmethod
    def from_dict(cls, data: object, where: str) -> Wall:
        """Build from ``{from: [x, y], to: [x, y], thickness: m}``."""
        item = _mapping(data, where)
        ends = []
        for key in ("from", "to"):
            p = item.get(key)
            if (not isinstance(p, Sequence) or isinstance(p, str) or len(p) != 2
                    or not all(isinstance(c, (int, float)) and not isinstance(c, bool)
                               and math.isfinite(c) for c in p)):
                raise ConfigError(f"{where}.{key}: expected [x, y], got {p!r}")
            ends.append((float(p[0]), float(p[1])))
        wall = cls(ends[0][0], ends[0][1], ends[1][0], ends[1][1],
                   _number(item, "thickness", where, 0.1, positive=True))
        if wall.length < 0.05:
            raise ConfigError(f"{where}: wall shorter than 5 cm ({ends})")
        return wall

    @property
    def length(self) -> float:
        """Length of the centre line (m)."""
        return math.hypot(self.x1 - self.x0, self.y1 - self.y0)

    def distance(self, x: float, y: float) -> float:
        """Distance (m) from (x, y) to the centre line."""
        dx, dy = self.x1 - self.x0, self.y1 - self.y0
        f = ((x - self.x0) * dx + (y - self.y0) * dy) / (dx * dx + dy * dy)
        f = min(max(f, 0.0), 1.0)
        return math.hypot(x - (self.x0 + f * dx), y - (self.y0 + f * dy))

    def ray_hits(self, x: float, y: float, cos_p: np.ndarray, sin_p: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Distance along each ray to the centre line (inf: missed) and where (m from x0, y0).

        ``cos_p``, ``sin_p``: ray directions in the world frame.
        """
        dx, dy = self.x1 - self.x0, self.y1 - self.y0
        ox, oy = self.x0 - x, self.y0 - y
        den = cos_p * dy - sin_p * dx
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (ox * dy - oy * dx) / den
            u = (ox * sin_p - oy * cos_p) / den
        ok = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
        return np.where(ok, t, np.inf), np.where(ok, u, 0.0) * self.length


def walls_hit(walls: Sequence[Wall], x: float, y: float, cos_p: np.ndarray,
              sin_p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest interior wall along each ray: distance (inf: none), its index, where on it."""
    dist = np.full(np.shape(cos_p), np.inf)
    index = np.full(np.shape(cos_p), -1, dtype=np.int32)
    along = np.zeros(np.shape(cos_p))
    for k, wall in enumerate(walls):
        t, u = wall.ray_hits(x, y, cos_p, sin_p)
        nearer = t < dist
        dist = np.where(nearer, t, dist)
        index = np.where(nearer, k, index)
        along = np.where(nearer, u, along)
    return dist, index, along


@dataclass(frozen=True)
class World:
    """The whole scene: room, landmarks (in configured order), distractors, occluders.

    ``walls`` are interior walls; ``teach_path`` an optional scripted path (x, y) through
    the scene that the route experiment teaches by driving it.
    """

    room: Room
    landmarks: tuple[Cylinder, ...]
    distractors: tuple[Cylinder, ...] = ()
    occluders: tuple[Occluder, ...] = ()
    camera_height: float = 1.0
    robot_radius: float = 0.26
    goals: dict[str, tuple[float, float]] = field(default_factory=dict)
    source: str = "<dict>"
    walls: tuple[Wall, ...] = ()
    teach_path: tuple[tuple[float, float], ...] = ()

    def line_of_sight(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        """Whether no interior wall crosses the segment (x0, y0)-(x1, y1)."""
        d = math.hypot(x1 - x0, y1 - y0)
        if d <= 0.0 or not self.walls:
            return True
        c, s = np.array([(x1 - x0) / d]), np.array([(y1 - y0) / d])
        dist = walls_hit(self.walls, x0, y0, c, s)[0]
        return bool(dist[0] >= d)

    @property
    def landmark_ids(self) -> tuple[str, ...]:
        """Landmark ids in configured (pair) order."""
        return tuple(lm.ident for lm in self.landmarks)

    def landmark(self, ident: str) -> Cylinder:
        """Return the landmark called ``ident`` (KeyError naming it otherwise)."""
        for lm in self.landmarks:
            if lm.ident == ident:
                return lm
        raise KeyError(f"no landmark {ident!r} in {self.source} (have {self.landmark_ids})")

    def landmark_xy(self) -> np.ndarray:
        """Return the (n, 2) landmark positions in configured order."""
        return np.array([[lm.x, lm.y] for lm in self.landmarks], dtype=float)

    def cylinders_at(self, t: float) -> list[Cylinder]:
        """Return every cylinder in the scene at time ``t`` (occluders at their place)."""
        cylinders = [*self.landmarks, *self.distractors]
        for occluder in self.occluders:
            cylinders.extend(occluder.cylinders(t))
        return cylinders

    def true_bearings(self, x: float, y: float, yaw: float) -> dict[str, float]:
        """Return the geometric bearing (rad, (-pi, pi], CCW, 0 = forward) of each landmark."""
        out = {}
        for lm in self.landmarks:
            b = math.atan2(lm.y - y, lm.x - x) - yaw
            out[lm.ident] = wrap_to_pi(b)
        return out

    def collides(self, x: float, y: float, radius: float | None = None) -> str | None:
        """Return what a robot disc at (x, y) touches (a landmark/distractor id, "wall"), or None.

        Occluders (people) are not obstacles here: they walk around the robot.
        """
        r = self.robot_radius if radius is None else radius
        if not self.room.contains(x, y, margin=r):
            return "wall"
        for wall in self.walls:
            if wall.distance(x, y) < r + 0.5 * wall.thickness:
                return "wall"
        for c in (*self.landmarks, *self.distractors):
            if math.hypot(c.x - x, c.y - y) < c.radius + r:
                return c.ident
        return None

    def ranges(self, x: float, y: float, yaw: float, angles: np.ndarray,
               max_range: float = math.inf) -> np.ndarray:
        """Simulated range sensor: distance (m) from (x, y) along each beam to the first hit.

        ``angles`` are beam directions in the robot frame (rad, CCW, 0 = ahead).  Walls,
        landmarks and distractors are hit (what :meth:`collides` treats as obstacles);
        beams with nothing within ``max_range`` read ``inf``.  Interior walls are hit at
        their centre line.
        """
        phi = yaw + np.asarray(angles, dtype=float)
        c, s = np.cos(phi), np.sin(phi)
        room = self.room
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(c > 0, (room.x_max - x) / c, np.where(c < 0, (room.x_min - x) / c,
                                                               np.inf))
            ty = np.where(s > 0, (room.y_max - y) / s, np.where(s < 0, (room.y_min - y) / s,
                                                               np.inf))
        hit = np.maximum(np.minimum(tx, ty), 0.0)
        if self.walls:
            hit = np.minimum(hit, walls_hit(self.walls, x, y, c, s)[0])
        for cyl in (*self.landmarks, *self.distractors):
            ox, oy = cyl.x - x, cyl.y - y
            along = ox * c + oy * s
            perp2 = ox * ox + oy * oy - along * along
            inside = cyl.radius ** 2 - perp2
            ok = (inside >= 0) & (along > 0)
            t = along - np.sqrt(np.maximum(inside, 0.0))
            hit = np.where(ok & (t >= 0) & (t < hit), t, hit)
        return np.where(hit <= max_range, hit, np.inf)

    def circumcircle(self) -> tuple[float, float, float]:
        """Return (cx, cy, r) of the circle through the first three landmarks (Sec. II-C)."""
        if len(self.landmarks) < 3:
            raise ConfigError(f"{self.source}: need three landmarks for the circumcircle")
        try:
            centre, radius = circumcircle(self.landmark_xy())
        except ConfigError as exc:
            raise ConfigError(f"{self.source}: {exc}") from None
        return (float(centre[0]), float(centre[1]), radius)

    @classmethod
    def from_dict(cls, data: object, source: str = "<dict>") -> World:
        """Build a world from a parsed scene mapping; ConfigError names the key at fault."""
        top = _mapping(data, source)
        room = Room.from_dict(top.get("room", {}), f"{source}: room")
        landmarks = tuple(Cylinder.from_dict(item, f"{source}: landmarks[{i}]", f"L{i + 1}")
                          for i, item in enumerate(_list(top.get("landmarks"),
                                                         f"{source}: landmarks")))
        if len(landmarks) < 3:
            raise ConfigError(f"{source}: landmarks: need at least 3, got {len(landmarks)}")
        ids = [lm.ident for lm in landmarks]
        if len(set(ids)) != len(ids):
            raise ConfigError(f"{source}: landmarks: duplicate ids in {ids}")
        distractors = tuple(
            Cylinder.from_dict(item, f"{source}: distractors[{i}]", f"D{i + 1}")
            for i, item in enumerate(_list(top.get("distractors"), f"{source}: distractors")))
        occluders = tuple(
            Occluder.from_dict(item, f"{source}: occluders[{i}]", f"person{i + 1}")
            for i, item in enumerate(_list(top.get("occluders"), f"{source}: occluders")))
        for c in (*landmarks, *distractors):
            if not room.contains(c.x, c.y, margin=c.radius):
                raise ConfigError(f"{source}: {c.ident} at ({c.x}, {c.y}) is not inside the "
                                  "room")
        walls = tuple(Wall.from_dict(item, f"{source}: walls[{i}]")
                      for i, item in enumerate(_list(top.get("walls"), f"{source}: walls")))
        for c in (*landmarks, *distractors):
            for i, wall in enumerate(walls):
                if wall.distance(c.x, c.y) < c.radius + 0.5 * wall.thickness:
                    raise ConfigError(f"{source}: {c.ident} at ({c.x}, {c.y}) stands in "
                                      f"walls[{i}]")
        teach_path = []
        for i, p in enumerate(_list(top.get("teach_path"), f"{source}: teach_path")):
            px, py, _ = parse_pose(p, f"{source}: teach_path[{i}]")
            if not room.contains(px, py):
                raise ConfigError(f"{source}: teach_path[{i}] ({px}, {py}) is not inside the "
                                  "room")
            teach_path.append((px, py))
        if len(teach_path) == 1:
            raise ConfigError(f"{source}: teach_path needs at least two points")
        goals: dict[str, tuple[float, float]] = {}
        for name, xy in _mapping(top.get("goals", {}), f"{source}: goals").items():
            x, y, _ = parse_pose(xy, f"{source}: goals.{name}")
            goals[str(name)] = (x, y)
        camera_height = _number(top, "camera_height", source, 1.0, positive=True)
        if camera_height >= room.height:
            raise ConfigError(f"{source}: camera_height {camera_height} must be below the "
                              f"ceiling ({room.height})")
        return cls(room=room, landmarks=landmarks, distractors=distractors,
                   occluders=occluders, camera_height=camera_height,
                   robot_radius=_number(top, "robot_radius", source, 0.26, minimum=0.0),
                   goals=goals, source=source, walls=walls, teach_path=tuple(teach_path))

    @classmethod
    def from_yaml(cls, path: str | Path) -> World:
        """Load a scene file; ConfigError names the file on a missing or malformed one."""
        path = Path(path)
        data = read_yaml(path, "scene file")
        if isinstance(data, Mapping) and "world" in data:
            data = data["world"]
        return cls.from_dict(data, source=str(path))

    def without_clutter(self) -> World:
        """Return the same world with no distractors and no occluders."""
        return World(room=self.room, landmarks=self.landmarks, camera_height=self.camera_height,
                     robot_radius=self.robot_radius, goals=dict(self.goals), source=self.source,
                     walls=self.walls, teach_path=self.teach_path)


def scene_path(name: str = "lab") -> Path:
    """Return the path of the installed scene ``config/<name>.yaml``."""
    try:
        return share_path(f"config/{name}.yaml")
    except OSError:  # ament index present but unconfigured: use the source checkout
        return Path(__file__).resolve().parents[2] / "config" / f"{name}.yaml"


def load_lab_world(name: str = "lab") -> World:
    """Load ``config/<name>.yaml`` (default: the lab scene, see docs/conventions.md)."""
    return World.from_yaml(scene_path(name))
