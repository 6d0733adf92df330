"""Floor plans: rooms, doorways, windows and the walls that follow from them.

Apartments are a rectangle split recursively (binary space partition) into 2-5 rooms;
adjacent rooms are joined by doorways along a random spanning tree of the adjacency
graph (plus sometimes one extra door), so all rooms form one navigable component.
Lofts are one open rectangle split into 3-4 zones, with partial partition walls that
make alcoves but always leave a wide opening.

All coordinates are metres, rounded to 1 cm, axis aligned. Walls are centred on the
room boundary lines; a room's ``rect`` is its interior (inside the wall faces).
"""

from __future__ import annotations

from dataclasses import dataclass, field

WALL_T = 0.1  # wall thickness
DOOR_H = 2.1  # doorway height


def r2(x: float) -> float:
    return round(float(x), 2) + 0.0


@dataclass
class Room:
    """A room of a floor plan: its unique name, kind, rectangle on the wall centre lines and its interior
    rectangle (filled in from the wall thickness)."""
    name: str  # unique, e.g. "living room", "bedroom 2"
    kind: str  # living | bedroom | kitchen | office | hallway (lofts: *_zone)
    line_rect: tuple  # (x0, y0, x1, y1) on the wall centre lines
    rect: tuple = ()  # interior, filled in __post_init__

    def __post_init__(self):
        x0, y0, x1, y1 = self.line_rect
        h = WALL_T / 2
        self.rect = (r2(x0 + h), r2(y0 + h), r2(x1 - h), r2(y1 - h))

    @property
    def size(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.line_rect
        return (r2(x1 - x0), r2(y1 - y0))

    @property
    def area(self) -> float:
        x0, y0, x1, y1 = self.rect
        return (x1 - x0) * (y1 - y0)

    @property
    def center(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.rect
        return ((x0 + x1) / 2, (y0 + y1) / 2)


@dataclass
class Opening:
    """A gap in a wall line: a doorway (with a frame) or a loft opening (no frame)."""

    axis: str  # 'x' if the wall line runs along x (constant y), 'y' if along y
    coord: float  # the constant coordinate of the wall line
    a: float  # start along the line
    b: float  # end along the line
    rooms: tuple  # names of the rooms it joins
    framed: bool = True
    height: float = DOOR_H


@dataclass
class Window:
    """A window in a wall line: the wall's axis and coordinate, its span ``a``-``b``, sill and top heights,
    the room it lights and its mullion grid."""
    axis: str
    coord: float
    a: float
    b: float
    sill: float
    top: float
    room: str
    inward: int  # +1 if the room lies on the + side of the line, else -1
    grid: tuple = (1, 1)  # mullion grid (columns, rows)


@dataclass
class WallLine:
    """A maximal wall segment on one line; openings and windows cut holes in it."""

    axis: str
    coord: float
    a: float
    b: float
    exterior: bool


@dataclass
class FloorPlan:
    """The plan of a home: footprint, storey height, rooms, openings (doorways), windows and wall segments."""
    family: str
    bounds: tuple  # footprint on wall centre lines (x0, y0, x1, y1)
    height: float
    rooms: list = field(default_factory=list)
    openings: list = field(default_factory=list)
    windows: list = field(default_factory=list)
    walls: list = field(default_factory=list)

    def room(self, name: str) -> Room:
        for r in self.rooms:
            if r.name == name:
                return r
        raise KeyError(name)


# ----------------------------------------------------------------------------- BSP
def _split(rng, rect, k, min_side, max_side):
    """Split ``rect`` into ``k`` rectangles; returns a list or None."""
    x0, y0, x1, y1 = rect
    w, d = x1 - x0, y1 - y0
    if k == 1:
        return [rect]
    k1 = int(rng.integers(1, k))
    k2 = k - k1
    along_x = w > d if abs(w - d) > 0.5 else bool(rng.random() < 0.5)
    length = w if along_x else d
    frac = k1 / k + float(rng.uniform(-0.12, 0.12))
    cut = r2((x0 if along_x else y0) + length * frac)
    if along_x:
        a, b = (x0, y0, cut, y1), (cut, y0, x1, y1)
    else:
        a, b = (x0, y0, x1, cut), (x0, cut, x1, y1)
    for sub, kk in ((a, k1), (b, k2)):
        sw, sd = sub[2] - sub[0], sub[3] - sub[1]
        if min(sw, sd) < min_side:
            return None
        # every sub-rectangle must be splittable into kk rooms no larger than max_side
        if kk == 1 and max(sw, sd) > max_side:
            return None
    ra = _split(rng, a, k1, min_side, max_side)
    rb = _split(rng, b, k2, min_side, max_side)
    if ra is None or rb is None:
        return None
    return ra + rb


def _shared_edge(r1, r2_):
    """The wall segment shared by two line-rects: (axis, coord, a, b) or None."""
    ax0, ay0, ax1, ay1 = r1
    bx0, by0, bx1, by1 = r2_
    eps = 1e-6
    for c1, c2 in ((ax1, bx0), (ax0, bx1)):
        if abs(c1 - c2) < eps:
            a, b = max(ay0, by0), min(ay1, by1)
            if b - a > eps:
                return ("y", c1, a, b)
    for c1, c2 in ((ay1, by0), (ay0, by1)):
        if abs(c1 - c2) < eps:
            a, b = max(ax0, bx0), min(ax1, bx1)
            if b - a > eps:
                return ("x", c1, a, b)
    return None


def _union_intervals(iv):
    iv = sorted(iv)
    out = []
    for a, b in iv:
        if out and a <= out[-1][1] + 1e-9:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def _wall_lines(rooms, bounds):
    """Maximal wall segments from all room edges (shared edges merged)."""
    lines: dict = {}
    bx0, by0, bx1, by1 = bounds
    for r in rooms:
        x0, y0, x1, y1 = r.line_rect
        for axis, coord, a, b in (("x", y0, x0, x1), ("x", y1, x0, x1), ("y", x0, y0, y1), ("y", x1, y0, y1)):
            lines.setdefault((axis, r2(coord)), []).append((a, b))
    walls = []
    for (axis, coord), iv in sorted(lines.items()):
        ext = (axis == "x" and coord in (r2(by0), r2(by1))) or (axis == "y" and coord in (r2(bx0), r2(bx1)))
        for a, b in _union_intervals(iv):
            walls.append(WallLine(axis, coord, r2(a), r2(b), ext))
    return walls


def _spanning_doors(rng, rooms, extra_door_p=0.3):
    n = len(rooms)
    edges = []
    for i in range(n):
        for j in range(i + 1, n):
            e = _shared_edge(rooms[i].line_rect, rooms[j].line_rect)
            if e is not None and e[3] - e[2] >= 1.4:
                edges.append((i, j, e))
    # random spanning tree (Kruskal over shuffled edges)
    order = rng.permutation(len(edges)) if edges else []
    parent = list(range(n))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    chosen, rest = [], []
    for k in order:
        i, j, e = edges[int(k)]
        if find(i) != find(j):
            parent[find(i)] = find(j)
            chosen.append(edges[int(k)])
        else:
            rest.append(edges[int(k)])
    if len({find(i) for i in range(n)}) != 1:
        return None
    if rest and rng.random() < extra_door_p:
        chosen.append(rest[0])
    doors = []
    for i, j, (axis, coord, a, b) in chosen:
        w = r2(rng.uniform(0.9, 1.05))
        lo, hi = a + WALL_T / 2 + 0.2, b - WALL_T / 2 - 0.2 - w
        if hi < lo:
            return None
        s = r2(rng.uniform(lo, hi))
        doors.append(Opening(axis, r2(coord), s, r2(s + w), (rooms[i].name, rooms[j].name), True, DOOR_H))
    return doors


def room_side_of(room: Room, axis: str, coord: float):
    """+1 if the room lies on the + side of the line, -1 on the - side, None if not on it."""
    x0, y0, x1, y1 = room.line_rect
    if axis == "x":
        if abs(y0 - coord) < 1e-6:
            return 1
        if abs(y1 - coord) < 1e-6:
            return -1
    else:
        if abs(x0 - coord) < 1e-6:
            return 1
        if abs(x1 - coord) < 1e-6:
            return -1
    return None


def _place_windows(rng, plan: FloorPlan, per_room, width_range, sill_range, top_range, grid_fn):
    for room in plan.rooms:
        nwin = per_room(room)
        if nwin <= 0:
            continue
        x0, y0, x1, y1 = room.line_rect
        bx0, by0, bx1, by1 = plan.bounds
        sides = []
        if abs(y0 - by0) < 1e-6:
            sides.append(("x", y0, x0, x1, 1))
        if abs(y1 - by1) < 1e-6:
            sides.append(("x", y1, x0, x1, -1))
        if abs(x0 - bx0) < 1e-6:
            sides.append(("y", x0, y0, y1, 1))
        if abs(x1 - bx1) < 1e-6:
            sides.append(("y", x1, y0, y1, -1))
        if not sides:
            continue
        order = rng.permutation(len(sides))
        placed = 0
        for k in order:
            if placed >= nwin:
                break
            axis, coord, a, b, inward = sides[int(k)]
            length = b - a
            w = r2(min(rng.uniform(*width_range), length - 1.0))
            if w < 0.7:
                continue
            lo, hi = a + 0.5, b - 0.5 - w
            if hi < lo:
                continue
            s = r2((lo + hi) / 2 + rng.uniform(-0.3, 0.3) * (hi - lo))
            s = min(max(s, lo), hi)
            plan.windows.append(
                Window(axis, r2(coord), r2(s), r2(s + w), r2(rng.uniform(*sill_range)),
                       r2(min(rng.uniform(*top_range), plan.height - 0.2)), room.name, inward, grid_fn(w))
            )
            placed += 1


# ------------------------------------------------------------------------ apartments
APARTMENT_PROGRAM = {
    2: ("living", "bedroom"),
    3: ("living", "bedroom", "kitchen"),
    4: ("living", "bedroom", "kitchen", "office|hallway"),
    5: ("living", "bedroom", "kitchen", "office", "hallway"),
}
ROOM_LABEL = {
    "living": "living room",
    "bedroom": "bedroom",
    "kitchen": "kitchen/dining",
    "office": "office",
    "hallway": "hallway",
}


def apartment_plan(rng) -> FloorPlan:
    """A 2-5 room apartment; retries its own draws until every constraint holds."""
    n = int(rng.integers(2, 6))  # drawn once: retries must not favour small homes
    for _ in range(2000):
        area = n * float(rng.uniform(14.0, 24.0))
        aspect = float(rng.uniform(1.0, 1.9))
        W = r2((area * aspect) ** 0.5)
        D = r2(area / W)
        if max(W, D) > 6.0 * n or min(W, D) < 2.6:
            continue
        rects = _split(rng, (0.0, 0.0, W, D), n, 2.6, 6.1)
        if rects is None:
            continue
        sizes = [(r[2] - r[0], r[3] - r[1]) for r in rects]
        if any(min(s) < 2.6 or max(s) > 6.1 for s in sizes):
            continue
        kinds = list(APARTMENT_PROGRAM[n])
        kinds = [k if "|" not in k else k.split("|")[int(rng.integers(0, 2))] for k in kinds]
        # biggest rect -> living, narrowest -> hallway, the rest shuffled
        idx = sorted(range(n), key=lambda i: -sizes[i][0] * sizes[i][1])
        assign = {idx[0]: "living"}
        rest = [k for k in kinds if k != "living"]
        free = idx[1:]
        if "hallway" in rest:
            h = min(free, key=lambda i: min(sizes[i]) * 10 + sizes[i][0] * sizes[i][1] / 100)
            assign[h] = "hallway"
            free.remove(h)
            rest.remove("hallway")
        for i, k in zip([free[int(j)] for j in rng.permutation(len(free))], rest):
            assign[i] = k
        rooms = [Room(ROOM_LABEL[assign[i]], assign[i], tuple(r2(v) for v in rects[i])) for i in range(n)]
        height = r2(rng.uniform(2.6, 3.0))
        plan = FloorPlan("apartments", (0.0, 0.0, W, D), height, rooms)
        doors = _spanning_doors(rng, rooms)
        if doors is None:
            continue
        plan.openings = doors
        plan.walls = _wall_lines(rooms, plan.bounds)
        _place_windows(
            rng, plan,
            per_room=lambda r: 0 if r.kind == "hallway" else (2 if r.kind == "living" and rng.random() < 0.5 else 1),
            width_range=(0.9, 1.7), sill_range=(0.9, 1.0), top_range=(2.1, 2.35),
            grid_fn=lambda w: (2 if w > 1.2 else 1, 1),
        )
        return plan
    raise RuntimeError("could not generate an apartment plan (this is a bug: report the seed)")


# ----------------------------------------------------------------------------- lofts
LOFT_ZONES = ("living_zone", "kitchen_zone", "dining_zone", "sleeping_zone", "work_zone")
ZONE_LABEL = {
    "living_zone": "living area",
    "kitchen_zone": "kitchen",
    "dining_zone": "dining area",
    "sleeping_zone": "sleeping alcove",
    "work_zone": "studio",
}


def loft_plan(rng) -> FloorPlan:
    for _ in range(500):
        W = r2(rng.uniform(8.5, 12.5))
        D = r2(rng.uniform(6.0, 8.5))
        n = int(rng.integers(3, 5))
        rects = _split(rng, (0.0, 0.0, W, D), n, 2.8, 7.5)
        if rects is None:
            continue
        kinds = ["living_zone", "kitchen_zone", "sleeping_zone", "dining_zone", "work_zone"][:n]
        if n == 4 and rng.random() < 0.5:
            kinds[3] = "work_zone"
        sizes = [(r[2] - r[0]) * (r[3] - r[1]) for r in rects]
        idx = sorted(range(n), key=lambda i: -sizes[i])
        assign = {idx[0]: "living_zone"}
        rest = kinds[1:]
        for i, k in zip([idx[1:][int(j)] for j in rng.permutation(n - 1)], rest):
            assign[i] = k
        rooms = [Room(ZONE_LABEL[assign[i]], assign[i], tuple(r2(v) for v in rects[i])) for i in range(n)]
        height = r2(rng.uniform(3.2, 3.8))
        plan = FloorPlan("lofts", (0.0, 0.0, W, D), height, rooms)
        # exterior walls
        walls = [w for w in _wall_lines(rooms, plan.bounds) if w.exterior]
        openings = []
        ok = True
        for i in range(n):
            for j in range(i + 1, n):
                e = _shared_edge(rooms[i].line_rect, rooms[j].line_rect)
                if e is None:
                    continue
                axis, coord, a, b = e
                length = b - a
                alcove = rooms[i].kind == "sleeping_zone" or rooms[j].kind == "sleeping_zone"
                if length >= 3.0 and (alcove or rng.random() < 0.5):
                    # a partition from one end, leaving an opening of >= 1.4 m
                    opening = r2(max(1.4, length * float(rng.uniform(0.4, 0.6))))
                    if rng.random() < 0.5:
                        walls.append(WallLine(axis, coord, r2(a), r2(b - opening), False))
                        openings.append(Opening(axis, coord, r2(b - opening), r2(b),
                                                (rooms[i].name, rooms[j].name), False, height))
                    else:
                        walls.append(WallLine(axis, coord, r2(a + opening), r2(b), False))
                        openings.append(Opening(axis, coord, r2(a), r2(a + opening),
                                                (rooms[i].name, rooms[j].name), False, height))
                else:
                    openings.append(Opening(axis, coord, r2(a), r2(b), (rooms[i].name, rooms[j].name),
                                            False, height))
        if not ok:
            continue
        plan.walls = walls
        plan.openings = openings
        _place_windows(
            rng, plan,
            per_room=lambda r: 2 if r.kind in ("living_zone", "dining_zone") else 1,
            width_range=(1.6, 2.6), sill_range=(0.45, 0.6), top_range=(2.7, 3.1),
            grid_fn=lambda w: (max(2, int(round(w / 0.55))), 3),
        )
        return plan
    raise RuntimeError("could not generate a loft plan (this is a bug: report the seed)")


def holes_on_line(plan: FloorPlan, axis: str, coord: float):
    """Doorways/openings and windows on one wall line: lists of (a, b) and Window."""
    ops = [o for o in plan.openings if o.axis == axis and abs(o.coord - coord) < 1e-6]
    wins = [w for w in plan.windows if w.axis == axis and abs(w.coord - coord) < 1e-6]
    return ops, wins
