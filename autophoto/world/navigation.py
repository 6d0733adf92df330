"""Poses on a lattice, the nine actions, an occupancy grid, collisions.

* :class:`Pose` snaps positions to a 5 cm lattice and headings to 10 degrees, so the
  same pose always gives the same view (views and features can be cached by
  :attr:`Pose.key`).
* :class:`Navigator` rasterises walls and furniture footprints into a 5 cm occupancy
  grid, inflates it by the agent radius and keeps the largest connected component (the
  one that holds the rooms). ``move(pose, action)`` applies one of the nine actions of
  the paper (indices from the authors' code, see :mod:`autophoto.constants`); a move
  that would collide leaves the agent where it is and reports ``collided=True``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..constants import (
    ACTION_NAMES,
    ACTION_TRANSLATION_M,
    ACTION_YAW_DEG,
    AGENT_RADIUS_M,
    N_ACTIONS,
    POSITION_LATTICE_M,
    YAW_LATTICE_DEG,
)
from ..errors import InputError

ACTIONS = dict(enumerate(ACTION_NAMES))
_Q = POSITION_LATTICE_M


@dataclass(frozen=True, init=False)
class Pose:
    """A camera pose on the lattice: x, y in metres (5 cm grid), yaw in degrees (10 deg grid).

    Yaw 0 looks along +x, 90 along +y (counter-clockwise, 'left' is positive).
    """

    x: float
    y: float
    yaw_deg: int
    key: tuple = field(compare=False, repr=False)

    def __init__(self, x: float, y: float, yaw_deg: float = 0):
        for n, v in (("x", x), ("y", y), ("yaw_deg", yaw_deg)):
            if not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(float(v)):
                raise InputError(f"Pose {n} must be a finite number, got {v!r}")
        ix, iy = int(round(float(x) / _Q)), int(round(float(y) / _Q))
        iyaw = int(round(float(yaw_deg) / YAW_LATTICE_DEG)) % (360 // YAW_LATTICE_DEG)
        object.__setattr__(self, "x", round(ix * _Q, 2) + 0.0)
        object.__setattr__(self, "y", round(iy * _Q, 2) + 0.0)
        object.__setattr__(self, "yaw_deg", iyaw * YAW_LATTICE_DEG)
        object.__setattr__(self, "key", (ix, iy, iyaw))

    def __iter__(self):
        return iter((self.x, self.y, self.yaw_deg))

    def to_dict(self) -> dict:
        return {"x": self.x, "y": self.y, "yaw_deg": self.yaw_deg}

    @classmethod
    def from_dict(cls, d) -> Pose:
        return cls(d["x"], d["y"], d["yaw_deg"])


def _cells(v: float) -> int:
    """Round to the nearest integer, halves away from zero (symmetric under negation)."""
    return int(math.copysign(math.floor(abs(v) + 0.5 + 1e-9), v))


def check_action(action) -> int:
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
        if isinstance(action, np.ndarray) and action.size == 1 and np.issubdtype(action.dtype, np.integer):
            action = int(action.reshape(()))
        else:
            raise InputError(f"action must be an integer in 0..{N_ACTIONS - 1}, got {action!r}")
    a = int(action)
    if not 0 <= a < N_ACTIONS:
        raise InputError(
            f"invalid action {a}: actions are " + ", ".join(f"{i} {n}" for i, n in ACTIONS.items())
        )
    return a


class Navigator:
    """Occupancy, free-space sampling and the action model of one scene."""

    def __init__(self, scene, radius: float = AGENT_RADIUS_M, cell: float = POSITION_LATTICE_M):
        if not 0.0 < radius < 1.0:
            raise InputError(f"agent radius must be in (0, 1) metres, got {radius}")
        if abs(cell - POSITION_LATTICE_M) > 1e-9:
            raise ValueError("the occupancy cell must equal the pose lattice (5 cm)")
        import cv2

        self.scene, self.radius, self.cell = scene, float(radius), float(cell)
        x0, y0, x1, y1 = scene.bounds
        self.ix0, self.iy0 = int(math.floor(x0 / cell)) - 2, int(math.floor(y0 / cell)) - 2
        self.nx = int(math.ceil(x1 / cell)) + 3 - self.ix0
        self.ny = int(math.ceil(y1 / cell)) + 3 - self.iy0
        # obstacle = any cell whose square touches a wall or a furniture footprint, or outside the home
        inside = np.zeros((self.ny, self.nx), dtype=bool)
        for r in scene.rooms:
            self._fill(inside, r.line_rect, True, conservative=False)
        occ = ~inside
        self.obstacle_rects = []
        for g in scene.desc.geoms:
            o = scene.objects[g.object_id]
            if o.category == "wall" and g.type == "box" and g.pos[2] - g.size[2] < 0.5:
                r = (g.pos[0] - g.size[0], g.pos[1] - g.size[1], g.pos[0] + g.size[0], g.pos[1] + g.size[1])
                self.obstacle_rects.append(r)
        for o in scene.objects:
            if o.footprint is not None:
                self.obstacle_rects.append(tuple(o.footprint))
        for r in self.obstacle_rects:
            self._fill(occ, r, True, conservative=True)
        self.occupied = occ
        free = (~occ).astype(np.uint8)
        dist = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * cell
        # a point in an obstacle lies within half a cell diagonal of an occupied cell centre
        self.clearance = dist
        nav = dist >= radius + cell * math.sqrt(0.5)
        n, labels = cv2.connectedComponents(nav.astype(np.uint8), connectivity=8)
        if n <= 1:
            raise InputError(f"scene {scene.name} has no navigable space for radius {radius}")
        counts = np.bincount(labels.ravel())
        counts[0] = 0
        main = int(np.argmax(counts))
        self.navigable = labels == main
        self.components = labels
        self._free_cells = np.argwhere(self.navigable)  # (iy, ix) rows

    # -- grid helpers ------------------------------------------------------------------------
    def _fill(self, grid, rect, value, conservative):
        c = self.cell
        x0, y0, x1, y1 = rect
        h = c / 2 if conservative else 0.0
        # cells whose centre lies inside the rect (grown by half a cell when conservative)
        ia = int(math.ceil((x0 - h) / c - 1e-9)) - self.ix0
        ib = int(math.floor((x1 + h) / c + 1e-9)) - self.ix0
        ja = int(math.ceil((y0 - h) / c - 1e-9)) - self.iy0
        jb = int(math.floor((y1 + h) / c + 1e-9)) - self.iy0
        ia, ja = max(ia, 0), max(ja, 0)
        ib, jb = min(ib, self.nx - 1), min(jb, self.ny - 1)
        if ib >= ia and jb >= ja:
            grid[ja : jb + 1, ia : ib + 1] = value

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        return int(round(x / self.cell)) - self.ix0, int(round(y / self.cell)) - self.iy0

    def is_navigable(self, x: float, y: float) -> bool:
        i, j = self.cell_of(x, y)
        return 0 <= i < self.nx and 0 <= j < self.ny and bool(self.navigable[j, i])

    @property
    def navigable_area(self) -> float:
        return float(self.navigable.sum()) * self.cell**2

    def room_at(self, x: float, y: float) -> str | None:
        for r in self.scene.rooms:
            x0, y0, x1, y1 = r.line_rect
            if x0 <= x <= x1 and y0 <= y <= y1:
                return r.name
        return None

    def room_navigable_area(self, room_name: str) -> float:
        """Navigable area (main component) inside one room's interior, m^2."""
        for r in self.scene.rooms:
            if r.name == room_name:
                x0, y0, x1, y1 = r.rect
                i0, j0 = self.cell_of(x0, y0)
                i1, j1 = self.cell_of(x1, y1)
                i0, j0 = max(i0, 0), max(j0, 0)
                return float(self.navigable[j0 : j1 + 1, i0 : i1 + 1].sum()) * self.cell**2
        raise KeyError(f"no room named {room_name!r}; rooms: {', '.join(r.name for r in self.scene.rooms)}")

    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the grid, for imshow."""
        c = self.cell
        return ((self.ix0 - 0.5) * c, (self.ix0 + self.nx - 0.5) * c, (self.iy0 - 0.5) * c,
                (self.iy0 + self.ny - 0.5) * c)

    # -- poses and actions -----------------------------------------------------------------
    def sample_pose(self, rng: np.random.Generator) -> Pose:
        """A uniformly random navigable pose of the main component with a random heading."""
        j, i = self._free_cells[int(rng.integers(0, len(self._free_cells)))]
        yaw = int(rng.integers(0, 360 // YAW_LATTICE_DEG)) * YAW_LATTICE_DEG
        return Pose((i + self.ix0) * self.cell, (j + self.iy0) * self.cell, yaw)

    def move(self, pose: Pose, action) -> tuple[Pose, bool]:
        """Apply an action; returns (new pose, collided). CAPTURE leaves the pose unchanged."""
        a = check_action(action)
        if not isinstance(pose, Pose):
            pose = Pose(*pose)
        step = ACTION_TRANSLATION_M[a]
        if step == 0:
            return Pose(pose.x, pose.y, pose.yaw_deg + ACTION_YAW_DEG[a]), False
        th = math.radians(pose.yaw_deg)
        # the displacement is rounded to whole lattice cells half AWAY from zero, so forward and
        # backward undo each other exactly (rounding the target half-to-even did not at 30 deg)
        dx, dy = _cells(step * math.cos(th) / _Q), _cells(step * math.sin(th) / _Q)
        target = Pose((pose.key[0] + dx) * _Q, (pose.key[1] + dy) * _Q, pose.yaw_deg)
        # the straight path, sampled every 2.5 cm, must stay in navigable cells
        n = max(2, int(math.ceil(abs(step) / (self.cell / 2))))
        for k in range(1, n + 1):
            t = k / n
            if not self.is_navigable(pose.x + t * (target.x - pose.x), pose.y + t * (target.y - pose.y)):
                return pose, True
        if not self.is_navigable(target.x, target.y):
            return pose, True
        return target, False

    def clearance_at(self, x: float, y: float) -> float:
        """Exact distance from (x, y) to the nearest wall or furniture footprint (metres)."""
        best = math.inf
        for x0, y0, x1, y1 in self.obstacle_rects:
            dx = max(x0 - x, 0.0, x - x1)
            dy = max(y0 - y, 0.0, y - y1)
            best = min(best, math.hypot(dx, dy))
        return best
