"""Furnishing rooms: groups of furniture placed the way people arrange them.

Every piece stands axis aligned with its back to a wall (or, in lofts, to an open zone
boundary for low pieces), in groups: sofa + coffee table + rug + TV; bed + nightstands +
lamps; table + chairs; desk + chair + shelf. Doorways keep a clear zone in front of
them. Placement draws from the room's own generator, so one room never shifts another.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import furniture as F
from .geometry import SceneDescription, wall_plane_quat, yaw_quat
from .layout import FloorPlan, Room, r2

SIDES = ("S", "N", "W", "E")
# Clearance the navigator demands around obstacles (agent radius + half a cell diagonal).
AGENT_CLEARANCE = 0.2 + 0.05 * 0.7072
SIDE_YAW = {"S": 0, "N": 180, "W": 270, "E": 90}  # yaw that turns a piece's front inward


def _overlaps(a, b, eps=1e-6) -> bool:
    return a[0] < b[2] - eps and b[0] < a[2] - eps and a[1] < b[3] - eps and b[1] < a[3] - eps


def _sub_intervals(base, holes):
    out = [base]
    for h0, h1 in holes:
        nxt = []
        for a, b in out:
            if h1 <= a or h0 >= b:
                nxt.append((a, b))
                continue
            if h0 > a:
                nxt.append((a, h0))
            if h1 < b:
                nxt.append((h1, b))
        out = nxt
    return [(a, b) for a, b in out if b - a > 1e-6]


@dataclass
class Placed:
    """A furniture piece placed in a room: its object id, position, yaw (degrees), height, the wall side it
    backs onto and its footprint rectangle."""
    oid: int
    piece: F.Piece
    x: float
    y: float
    yaw: int
    z: float
    side: str | None
    rect: tuple


class RoomPlacer:
    """Furnishes one room: places pieces against walls and in the open, keeps their footprints clear of each
    other, of doorways and of windows, and can roll back a group it could not complete (a desk without its
    chair)."""
    def __init__(self, desc: SceneDescription, style, plan: FloorPlan, room: Room, rng: np.random.Generator):
        self.desc, self.style, self.plan, self.room, self.rng = desc, style, plan, room, rng
        self.rect = room.rect
        self.placed: list[Placed] = []
        self.taken: list[tuple] = []
        self.reserved: list[tuple] = []
        self.side_items: dict[str, list] = {s: [] for s in SIDES}  # (t0, t1, top)
        self.sparse = False
        self._analyse_sides()

    # -- geometry of the room's sides ------------------------------------------------------
    def side_line(self, side):
        x0, y0, x1, y1 = self.room.line_rect
        return {"S": ("x", y0), "N": ("x", y1), "W": ("y", x0), "E": ("y", x1)}[side]

    def side_span(self, side):
        x0, y0, x1, y1 = self.rect
        return (x0, x1) if side in ("S", "N") else (y0, y1)

    def _analyse_sides(self):
        self.openings = {s: [] for s in SIDES}
        self.windows = {s: [] for s in SIDES}
        self.wall_cover = {s: [] for s in SIDES}
        for s in SIDES:
            axis, coord = self.side_line(s)
            lo, hi = self.side_span(s)
            for o in self.plan.openings:
                if o.axis == axis and abs(o.coord - coord) < 1e-6 and min(o.b, hi) > max(o.a, lo):
                    self.openings[s].append((o.a, o.b))
            for w in self.plan.windows:
                if w.axis == axis and abs(w.coord - coord) < 1e-6 and min(w.b, hi) > max(w.a, lo):
                    self.windows[s].append((w.a, w.b, w.sill))
            cover = []
            for wl in self.plan.walls:
                if wl.axis == axis and abs(wl.coord - coord) < 1e-6:
                    a, b = max(wl.a, lo), min(wl.b, hi)
                    if b > a:
                        cover.append((a, b))
            self.wall_cover[s] = _sub_intervals((lo, hi), [])
            free = []
            for a, b in cover:
                free += _sub_intervals((a, b), [(o0, o1) for o0, o1 in self.openings[s]])
            self.wall_cover[s] = free
            # keep doorways clear: a zone in front of every opening
            for a, b in self.openings[s]:
                if b - a > 2.2:  # a wide loft opening: keep a central passage only
                    m = (a + b) / 2
                    a, b = m - 0.75, m + 0.75
                self.reserved.append(self._strip(s, a - 0.15, b + 0.15, 0.0, 1.0))

    def _strip(self, side, t0, t1, o0, o1):
        """Rect of the band [t0, t1] along a side, from o0 to o1 metres into the room."""
        x0, y0, x1, y1 = self.rect
        if side == "S":
            return (t0, y0 + o0, t1, y0 + o1)
        if side == "N":
            return (t0, y1 - o1, t1, y1 - o0)
        if side == "W":
            return (x0 + o0, t0, x0 + o1, t1)
        return (x1 - o1, t0, x1 - o0, t1)

    def side_length(self, side):
        lo, hi = self.side_span(side)
        return hi - lo

    def wall_free_length(self, side):
        return sum(b - a for a, b in self.wall_cover[side])

    # -- placing -----------------------------------------------------------------------------
    def _circulation_ok(self, rects) -> bool:
        """All doorways of the room reachable from each other through free floor, for a
        disc of the agent's radius (same inflation as the Navigator), and that free
        floor large enough."""
        import cv2

        c = 0.05
        x0, y0, x1, y1 = self.rect
        nx, ny = int(round((x1 - x0) / c)), int(round((y1 - y0) / c))
        if nx < 2 or ny < 2:
            return True
        occ = np.zeros((ny, nx), dtype=np.uint8)
        for r in rects:
            i0 = max(int(np.floor((r[0] - x0) / c)), 0)
            i1 = min(int(np.ceil((r[2] - x0) / c)), nx)
            j0 = max(int(np.floor((r[1] - y0) / c)), 0)
            j1 = min(int(np.ceil((r[3] - y0) / c)), ny)
            occ[j0:j1, i0:i1] = 1
        free = np.pad(1 - occ, 1, constant_values=0)  # the room's walls border the grid
        dist = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1] * c
        ok = (dist >= AGENT_CLEARANCE).astype(np.uint8)
        n, labels = cv2.connectedComponents(ok, connectivity=8)
        comps = set()
        for s in SIDES:
            for a, b in self.openings[s]:
                lo, hi = self.side_span(s)
                t = (max(a, lo) + min(b, hi)) / 2
                px, py = {"S": (t, y0 + AGENT_CLEARANCE + 0.05), "N": (t, y1 - AGENT_CLEARANCE - 0.05),
                          "W": (x0 + AGENT_CLEARANCE + 0.05, t), "E": (x1 - AGENT_CLEARANCE - 0.05, t)}[s]
                i = min(max(int((px - x0) / c), 0), nx - 1)
                j = min(max(int((py - y0) / c), 0), ny - 1)
                comps.add(int(labels[j, i]))
        if not comps:
            return True
        if 0 in comps or len(comps) > 1:
            return False
        area = float((labels == comps.pop()).sum()) * c * c
        return area >= min(1.5, 0.3 * self.room.area)

    def rect_of(self, piece, x, y, yaw):
        ew, ed = F.footprint_extent(piece, yaw)
        return (r2(x - ew / 2), r2(y - ed / 2), r2(x + ew / 2), r2(y + ed / 2))

    def fits(self, rect, margin=0.03, ignore_reserved=False, host=None) -> bool:
        """Inside the room, clear of placed pieces (except ``host``: a chair may tuck
        under its table) and, unless ``ignore_reserved``, of the doorway zones."""
        x0, y0, x1, y1 = self.rect
        if rect[0] < x0 - 1e-6 or rect[1] < y0 - 1e-6 or rect[2] > x1 + 1e-6 or rect[3] > y1 + 1e-6:
            return False
        grown = (rect[0] - margin, rect[1] - margin, rect[2] + margin, rect[3] + margin)
        skip = host.rect if host is not None else None
        if any(_overlaps(grown, t) for t in self.taken if t != skip):
            return False
        if not ignore_reserved and any(_overlaps(rect, t) for t in self.reserved):
            return False
        return True

    def commit(self, piece: F.Piece, x, y, yaw, z=0.0, side=None, blocks=None, role_map=None) -> Placed | None:
        """Add a piece. A blocking piece that would cut the room's doorways off from each
        other (or leave too little floor reachable) is rolled back: returns None."""
        blocks = piece.blocks if blocks is None else blocks
        rect = self.rect_of(piece, x, y, yaw)
        if blocks and not self._circulation_ok(self.taken + [rect]):
            return None
        oid = self.desc.new_object(piece.category, self.room.name, footprint=rect if blocks else None)
        role_map = role_map or {}
        for part in piece.parts:
            lx, ly = F.rotate_local(part.pos[0], part.pos[1], yaw)
            pos = (round(x + lx, 4), round(y + ly, 4), round(z + part.pos[2], 4))
            mat = role_map.get(part.role) or self.style.resolve(part.role)
            if part.type == "plane":  # a picture facing the piece's front
                q = wall_plane_quat((yaw + 90) % 360)
                self.desc.add_geom(oid, "plane", part.size, pos, q, material=mat)
                continue
            size = part.size
            if part.type in ("box", "ellipsoid") and (yaw // 90) % 2 == 1:
                size = (size[1], size[0], size[2])
            self.desc.add_geom(oid, part.type, size, pos, material=mat)
        p = Placed(oid, piece, x, y, yaw, z, side, rect)
        self.placed.append(p)
        if blocks:
            self.taken.append(rect)
        if side is not None:
            t0, t1 = (rect[0], rect[2]) if side in ("S", "N") else (rect[1], rect[3])
            self.side_items[side].append((t0, t1, z + piece.h))
        return p

    def rollback(self, placed: Placed) -> None:
        """Take out ``placed``, which must be the last piece committed (its object and geoms)."""
        d = self.desc
        if not self.placed or self.placed[-1] is not placed or d.objects[-1].id != placed.oid:
            raise ValueError("only the last piece committed can be rolled back")
        self.placed.pop()
        d.objects.pop()
        while d.geoms and d.geoms[-1].object_id == placed.oid:
            d.geoms.pop()
        if placed.rect in self.taken:
            self.taken.remove(placed.rect)
        if placed.side is not None:
            self.side_items[placed.side].pop()

    def against(self, side, piece, t, gap=0.02):
        """Centre and yaw of a piece whose back is against ``side`` at position t."""
        x0, y0, x1, y1 = self.rect
        yaw = SIDE_YAW[side]
        o = gap + piece.d / 2
        if side == "S":
            return t, y0 + o, yaw
        if side == "N":
            return t, y1 - o, yaw
        if side == "W":
            return x0 + o, t, yaw
        return x1 - o, t, yaw

    def wall_spot(self, piece, sides=None, tall=None, need_wall=True, align="random", gap=0.02, margin=0.03):
        """Find a place with the piece's back to a side; returns (x, y, yaw, side) or None."""
        sides = list(sides) if sides is not None else [SIDES[int(i)] for i in self.rng.permutation(4)]
        tall = piece.h > 0.8 if tall is None else tall
        half = piece.w / 2
        for side in sides:
            lo, hi = self.side_span(side)
            if hi - lo < piece.w:
                continue
            holes = [(a - 0.1, b + 0.1) for a, b in self.openings[side]]
            if tall:
                holes += [(a - 0.05, b + 0.05) for a, b, sill in self.windows[side]]
            else:
                holes += [(a - 0.05, b + 0.05) for a, b, sill in self.windows[side] if sill < piece.h + 0.03]
            allowed = self.wall_cover[side] if need_wall else [(lo, hi)]
            cands = []
            for a, b in allowed:
                for a2, b2 in _sub_intervals((a, b), holes):
                    n = int((b2 - a2 - piece.w) / 0.05)
                    cands += [a2 + half + 0.05 * k for k in range(n + 1)] if b2 - a2 >= piece.w else []
            if not cands:
                continue
            mid = (lo + hi) / 2
            if align == "center":
                cands.sort(key=lambda t: abs(t - mid))
            elif align == "corner":
                cands.sort(key=lambda t: min(t - lo, hi - t))
            else:
                cands = [cands[int(i)] for i in self.rng.permutation(len(cands))]
            for t in cands[:80]:
                x, y, yaw = self.against(side, piece, t, gap)
                rect = self.rect_of(piece, x, y, yaw)
                if self.fits(rect, margin) and (not piece.blocks or self._circulation_ok(self.taken + [rect])):
                    return x, y, yaw, side
        return None

    def place_wall(self, piece, **kw):
        spot = self.wall_spot(piece, **kw)
        if spot is None:
            return None
        x, y, yaw, side = spot
        return self.commit(piece, x, y, yaw, side=side)

    def place_free(self, piece, x, y, yaw, margin=0.03, ignore_reserved=False, host=None):
        rect = self.rect_of(piece, x, y, yaw)
        if not self.fits(rect, margin, ignore_reserved, host):
            return None
        return self.commit(piece, x, y, yaw)

    def place_on(self, host: Placed, piece, dx=0.0, dy=0.0, yaw=None):
        lx, ly = F.rotate_local(dx, dy, host.yaw)
        return self.commit(piece, host.x + lx, host.y + ly, host.yaw if yaw is None else yaw,
                           z=host.piece.top or host.piece.h, blocks=False)

    def in_front(self, host: Placed, dist):
        """Point ``dist`` metres in front of the host's front face (on its centre line)."""
        fx, fy = F.rotate_local(0.0, 1.0, host.yaw)
        return host.x + fx * (host.piece.d / 2 + dist), host.y + fy * (host.piece.d / 2 + dist)

    def corner_plant(self, tall=None):
        piece = F.make_plant(F.piece_rng(self.rng), tall)
        x0, y0, x1, y1 = self.rect
        corners = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)]
        for k in self.rng.permutation(4):
            cx, cy = corners[int(k)]
            x = cx + (piece.w / 2 + 0.05) * (1 if cx == x0 else -1)
            y = cy + (piece.d / 2 + 0.05) * (1 if cy == y0 else -1)
            if self.place_free(piece, x, y, 0) is not None:
                return True
        return self.place_wall(piece, tall=True) is not None

    def art(self, sides=None, width=None, center_over: Placed | None = None, count=1):
        """Hang framed art on free wall above anything lower than its bottom edge."""
        n = 0
        for _ in range(count * 4):
            if n >= count:
                break
            piece = F.make_wall_art(F.piece_rng(self.rng), w=width)
            zc = r2(min(self.plan.height - 0.35 - piece.h / 2, float(self.rng.uniform(1.45, 1.65))))
            if center_over is not None and center_over.side is not None:
                side = center_over.side
                t = center_over.x if side in ("S", "N") else center_over.y
                cands = [(side, t)]
                zc = r2(min(self.plan.height - 0.3 - piece.h / 2,
                            max(zc, center_over.piece.h + 0.25 + piece.h / 2)))
            else:
                ss = list(sides) if sides else [SIDES[int(i)] for i in self.rng.permutation(4)]
                cands = []
                for s in ss:
                    for a, b in self.wall_cover[s]:
                        if b - a >= piece.w + 0.3:
                            cands.append((s, (a + b) / 2 + float(self.rng.uniform(-0.25, 0.25)) * (b - a - piece.w - 0.3)))
            for side, t in cands:
                bottom = zc - piece.h / 2
                t0, t1 = t - piece.w / 2, t + piece.w / 2
                ok = any(a <= t0 and t1 <= b for a, b in self.wall_cover[side])
                ok = ok and not any(min(t1, b + 0.1) > max(t0, a - 0.1) for a, b, _ in self.windows[side])
                ok = ok and not any(min(t1, i1) > max(t0, i0) and top > bottom - 0.08
                                    for i0, i1, top in self.side_items[side])
                if not ok:
                    continue
                x, y, yaw = self.against(side, piece, t, gap=0.003)
                self.commit(piece, x, y, yaw, z=zc, side=side, blocks=False, role_map={"art": self.style.art()})
                n += 1
                break
        return n

    def ceiling_light(self, x=None, y=None, pendant=None, drop=None):
        cx, cy = self.room.center
        x = cx if x is None else x
        y = cy if y is None else y
        pendant = self.plan.family == "lofts" if pendant is None else pendant
        drop = drop if drop is not None else (float(self.rng.uniform(0.6, 1.0)) if pendant else 0.0)
        piece = F.make_ceiling_light(F.piece_rng(self.rng), pendant=pendant, drop=round(drop, 2))
        return self.commit(piece, x, y, 0, z=self.plan.height, blocks=False)

    def rug_under(self, x, y, w, d, yaw=0):
        x0, y0, x1, y1 = self.rect
        w = min(w, (x1 - x0) - 0.3) if yaw % 180 == 0 else min(w, (y1 - y0) - 0.3)
        d = min(d, (y1 - y0) - 0.3) if yaw % 180 == 0 else min(d, (x1 - x0) - 0.3)
        piece = F.make_rug(self.rng, r2(w), r2(d))
        rect = self.rect_of(piece, x, y, yaw)
        x = min(max(x, x0 + (rect[2] - rect[0]) / 2 + 0.1), x1 - (rect[2] - rect[0]) / 2 - 0.1)
        y = min(max(y, y0 + (rect[3] - rect[1]) / 2 + 0.1), y1 - (rect[3] - rect[1]) / 2 - 0.1)
        return self.commit(piece, x, y, yaw, blocks=False, role_map={"rug": self.style.rug()})

    def curtains(self):
        if self.plan.family != "apartments" and self.rng.random() < 0.5:
            return
        for s in SIDES:
            for a, b, _sill in self.windows[s]:
                for t in (a - 0.2, b + 0.2):
                    piece = F.make_curtain(F.piece_rng(self.rng), r2(self.plan.height - 0.1))
                    lo, hi = self.side_span(s)
                    if t - piece.w / 2 < lo or t + piece.w / 2 > hi:
                        continue
                    if any(min(t + piece.w / 2, b2 + 0.1) > max(t - piece.w / 2, a2 - 0.1)
                           for a2, b2 in self.openings[s]):
                        continue
                    x, y, yaw = self.against(s, piece, t, gap=0.01)
                    if self.fits(self.rect_of(piece, x, y, yaw), margin=0.0, ignore_reserved=False):
                        self.commit(piece, x, y, yaw, side=s)

    def sides_by_free_length(self):
        return sorted(SIDES, key=lambda s: -self.wall_free_length(s) - 0.01 * float(self.rng.random()))

    def opposite(self, side):
        return {"S": "N", "N": "S", "W": "E", "E": "W"}[side]


# ----------------------------------------------------------------------------- programs
def _rng(p):
    return F.piece_rng(p.rng)


def furnish_living(p: RoomPlacer, loft=False):
    sides = p.sides_by_free_length()
    sofa = F.make_sofa(_rng(p), low=loft)
    s = p.place_wall(sofa, sides=sides[:3], tall=False, need_wall=not loft, align="center")
    if s is None:
        s = p.place_wall(F.make_sofa(_rng(p), w=1.6, low=loft), tall=False, need_wall=False)
    if s is not None:
        ct = F.make_coffee_table(_rng(p), round_top=loft and p.rng.random() < 0.6)
        cx, cy = p.in_front(s, 0.42 + ct.d / 2)
        table = p.place_free(ct, cx, cy, s.yaw)
        rx, ry = p.in_front(s, 0.9)
        p.rug_under(rx, ry, sofa.w + float(p.rng.uniform(0.3, 0.8)), float(p.rng.uniform(1.6, 2.2)), s.yaw)
        if table is not None and p.rng.random() < 0.8:
            deco = F.make_vase(_rng(p)) if p.rng.random() < 0.5 else F.make_book_stack(_rng(p))
            p.place_on(table, deco, dx=float(p.rng.uniform(-0.2, 0.2)))
        opp = p.opposite(s.side)
        tvc = F.make_tv_cabinet(_rng(p))
        t_sofa = s.x if s.side in ("S", "N") else s.y
        spot = None
        if p.side_length(opp) >= tvc.w:
            x, y, yaw = p.against(opp, tvc, t_sofa)
            if p.fits(p.rect_of(tvc, x, y, yaw)):
                spot = (x, y, yaw, opp)
            else:
                spot = p.wall_spot(tvc, sides=[opp], tall=False)
        if spot is not None:
            cab = p.commit(tvc, spot[0], spot[1], spot[2], side=spot[3])
        if spot is not None and cab is not None:
            tv = p.place_on(cab, F.make_tv(_rng(p), w_max=tvc.w - 0.2), dy=-0.05)
            p.side_items[spot[3]].append((cab.rect[0] if spot[3] in "SN" else cab.rect[1],
                                          cab.rect[2] if spot[3] in "SN" else cab.rect[3], cab.piece.h + tv.piece.h))
            if p.rng.random() < 0.6:
                p.place_on(cab, F.make_vase(_rng(p)),
                           dx=tvc.w / 2 - 0.15)
        # armchair beside the coffee table, facing it
        if table is not None and not p.sparse:
            for sgn in p.rng.permutation([-1, 1]):
                ac = F.make_armchair(_rng(p))
                lx, ly = F.rotate_local(int(sgn) * (ct.w / 2 + 0.35 + ac.d / 2), 0.0, s.yaw)
                yaw = (s.yaw + (90 if sgn > 0 else -90)) % 360
                if p.place_free(ac, table.x + lx, table.y + ly, yaw) is not None:
                    break
        # lamp and side table at the sofa's ends
        for sgn, maker in ((1, F.make_floor_lamp), (-1, F.make_side_table)):
            piece = maker(_rng(p))
            lx, ly = F.rotate_local(sgn * (sofa.w / 2 + piece.w / 2 + 0.06), -sofa.d / 2 + piece.d / 2 + 0.05, s.yaw)
            placed = p.place_free(piece, s.x + lx, s.y + ly, s.yaw)
            if placed is not None and maker is F.make_side_table:
                p.place_on(placed, F.make_table_lamp(_rng(p)) if p.rng.random() < 0.6 else F.make_vase(_rng(p)))
        p.art(center_over=s, width=round(min(1.3, sofa.w * 0.6), 2))
    if not p.sparse:
        p.place_wall(F.make_bookshelf(_rng(p), open_metal=loft), tall=True)
        p.corner_plant()
    p.corner_plant(tall=True)
    p.art(count=1)
    p.curtains()
    p.ceiling_light()


def furnish_bedroom(p: RoomPlacer, loft=False):
    bed = F.make_bed(_rng(p), low=loft)
    b = None
    for side in p.sides_by_free_length():
        need = bed.w + 1.1
        if p.wall_free_length(side) < need and not loft:
            continue
        # leave room for nightstands on both sides
        probe = F.Piece("bed", need, bed.d, bed.h)
        spot = p.wall_spot(probe, sides=[side], tall=False, need_wall=not loft, align="center")
        if spot is not None:
            b = p.commit(bed, spot[0], spot[1], spot[2], side=side)
            if b is not None:
                break
    if b is None:
        b = p.place_wall(bed, tall=False, need_wall=False)
    if b is not None:
        for sgn in (-1, 1):
            ns = F.make_nightstand(_rng(p))
            lx, ly = F.rotate_local(sgn * (bed.w / 2 + ns.w / 2 + 0.05), -bed.d / 2 + ns.d / 2 + 0.0, b.yaw)
            n = p.place_free(ns, b.x + lx, b.y + ly, b.yaw)
            if n is not None:
                p.side_items[b.side].append((n.rect[0] if b.side in "SN" else n.rect[1],
                                             n.rect[2] if b.side in "SN" else n.rect[3], ns.h + 0.5))
                p.place_on(n, F.make_table_lamp(_rng(p)))
        rx, ry = p.in_front(b, -0.5)
        p.rug_under(rx, ry, bed.w + 0.9, float(p.rng.uniform(1.4, 1.9)), b.yaw)
        p.art(center_over=b, width=round(min(1.4, bed.w * 0.7), 2))
    if loft:
        p.place_wall(F.make_bookshelf(_rng(p), open_metal=True), tall=True)
    else:
        p.place_wall(F.make_wardrobe(_rng(p)), tall=True)
    if p.rng.random() < 0.5 and not p.sparse:
        p.place_wall(F.make_armchair(_rng(p)), tall=False)
    if p.rng.random() < 0.5 and not p.sparse:
        d = p.place_wall(F.make_sideboard(_rng(p), w=1.0), tall=False)
        if d is not None:
            p.place_on(d, F.make_vase(_rng(p)))
    p.corner_plant()
    p.art()
    p.curtains()
    p.ceiling_light()


def furnish_kitchen(p: RoomPlacer, loft=False, dining=True):
    sides = p.sides_by_free_length()
    counter = None
    for uppers in ((False,) if loft else (True, False)):
        w = min(3.0, max(1.6, p.wall_free_length(sides[0]) - 0.9))
        piece = F.make_kitchen_counter(_rng(p), w=round(w, 2), uppers=uppers)
        counter = p.place_wall(piece, sides=sides[:2], tall=uppers, align="corner")
        if counter is not None:
            break
    if counter is not None:
        fr = F.make_fridge(_rng(p))
        for sgn in p.rng.permutation([-1, 1]):
            lx, ly = F.rotate_local(int(sgn) * (counter.piece.w / 2 + fr.w / 2 + 0.02), -counter.piece.d / 2 + fr.d / 2,
                                    counter.yaw)
            x, y = counter.x + lx, counter.y + ly
            if p.fits(p.rect_of(fr, x, y, counter.yaw)) and p.commit(fr, x, y, counter.yaw, side=counter.side):
                break
        else:
            p.place_wall(fr, tall=True)
        if p.rng.random() < 0.7:
            p.place_on(counter, F.make_bowl(_rng(p)), dx=float(p.rng.uniform(-0.5, 0.5)), dy=0.05)
    if loft:
        isl = F.make_kitchen_island(_rng(p))
        if counter is not None:
            ix, iy = p.in_front(counter, 1.05 + isl.d / 2)
            island = p.place_free(isl, ix, iy, (counter.yaw + 180) % 360)
            if island is not None:
                for k in (-1, 1):
                    st = F.make_stool(_rng(p))
                    lx, ly = F.rotate_local(k * 0.45, isl.d / 2 + 0.2, island.yaw)
                    p.place_free(st, island.x + lx, island.y + ly, island.yaw, ignore_reserved=True, host=island)
    if dining:
        _dining_group(p, loft)
    p.corner_plant()
    p.art()
    p.curtains()
    if not any(pl.piece.category == "ceiling_light" for pl in p.placed):
        p.ceiling_light()


def _dining_group(p: RoomPlacer, loft=False):
    x0, y0, x1, y1 = p.rect
    table = F.make_dining_table(_rng(p), legs="trestle" if loft else "wood")
    free_w, free_d = x1 - x0, y1 - y0
    yaw = 0 if free_w >= free_d else 90
    cands = []
    for fx in np.linspace(0.3, 0.7, 5):
        for fy in np.linspace(0.3, 0.7, 5):
            cands.append((x0 + (x1 - x0) * fx, y0 + (y1 - y0) * fy))
    cands.sort(key=lambda c: (c[0] - (x0 + x1) / 2) ** 2 + (c[1] - (y0 + y1) / 2) ** 2 + 0.3 * float(p.rng.random()))
    # test the table together with the chair ring
    ring = F.Piece("dining_table", table.w + 0.3, table.d + 1.0, 0.75)
    for cx, cy in cands:
        # the chair ring must leave the doorways connected too
        if p.fits(p.rect_of(ring, cx, cy, yaw), margin=0.05) and p._circulation_ok(  # noqa: SLF001 - the planner is this module's
                p.taken + [p.rect_of(ring, cx, cy, yaw)]):
            t = p.commit(table, cx, cy, yaw)
            break
    else:
        return None
    n_side = 2 if table.w < 1.7 else 3
    for sgn in (-1, 1):
        for k in range(n_side):
            ch = F.make_chair(_rng(p), style="metal" if loft and p.rng.random() < 0.5 else "wood") \
                if not (loft and sgn > 0 and p.rng.random() < 0.5) else None
            if ch is None:
                bench = F.make_bench(_rng(p), w=round(table.w - 0.2, 2))
                lx, ly = F.rotate_local(0, sgn * (table.d / 2 + 0.12), yaw)
                p.place_free(bench, cx + lx, cy + ly, (yaw + (180 if sgn > 0 else 0)) % 360, margin=0.0,
                             ignore_reserved=True, host=t)
                break
            off = (k - (n_side - 1) / 2) * (table.w / n_side)
            lx, ly = F.rotate_local(off, sgn * (table.d / 2 + 0.12), yaw)
            p.place_free(ch, cx + lx, cy + ly, (yaw + (180 if sgn > 0 else 0)) % 360, margin=0.0,
                         ignore_reserved=True, host=t)
    p.place_on(t, F.make_vase(_rng(p)) if p.rng.random() < 0.5 else F.make_bowl(_rng(p)))
    if p.plan.family == "lofts":
        for k in (-1, 1):
            lx, ly = F.rotate_local(k * table.w / 4, 0, yaw)
            p.ceiling_light(cx + lx, cy + ly, pendant=True, drop=round(p.plan.height - 1.95, 2))
    else:
        p.ceiling_light(cx, cy, pendant=True, drop=round(p.plan.height - 2.05, 2))
    return t


def furnish_dining(p: RoomPlacer, loft=False):
    _dining_group(p, loft)
    sb = p.place_wall(F.make_sideboard(_rng(p)), tall=False)
    if sb is not None:
        p.place_on(sb, F.make_vase(_rng(p)), dx=-0.3)
        p.art(center_over=sb)
    p.corner_plant(tall=True)
    p.art()
    p.curtains()


def furnish_office(p: RoomPlacer, loft=False):
    desk = p.place_wall(F.make_desk(_rng(p)), tall=True, need_wall=not loft)
    if desk is not None:
        oc = F.make_office_chair(_rng(p))
        x, y = p.in_front(desk, -0.05 + oc.d / 2)
        if p.place_free(oc, x, y, (desk.yaw + 180) % 360, margin=0.0, host=desk) is None:
            # rare (no seed of the first three splits needed it): a desk without its chair is
            # not a work place; take the desk out again (it is the last piece placed)
            p.rollback(desk)
            desk = None
    if desk is not None:
        p.side_items[desk.side].append((desk.rect[0] if desk.side in "SN" else desk.rect[1],
                                        desk.rect[2] if desk.side in "SN" else desk.rect[3], 1.25))
        if p.rng.random() < 0.6:
            p.place_on(desk, F.make_table_lamp(_rng(p)), dx=-desk.piece.w / 2 + 0.18, dy=-0.1)
    for _ in range(1 if p.sparse else int(p.rng.integers(1, 3))):
        p.place_wall(F.make_bookshelf(_rng(p), open_metal=loft), tall=True)
    if p.rng.random() < 0.6 and not p.sparse:
        ac = p.place_wall(F.make_armchair(_rng(p)), tall=False)
        if ac is not None:
            lx, ly = F.rotate_local(ac.piece.w / 2 + 0.25, -0.2, ac.yaw)
            p.place_free(F.make_floor_lamp(_rng(p)), ac.x + lx, ac.y + ly, ac.yaw)
    cx, cy = p.room.center
    p.rug_under(cx, cy, float(p.rng.uniform(1.4, 2.0)), float(p.rng.uniform(1.2, 1.6)))
    p.corner_plant(tall=True)
    p.art(count=2)
    p.curtains()
    p.ceiling_light()


def furnish_hallway(p: RoomPlacer, loft=False):
    x0, y0, x1, y1 = p.rect
    along_x = (x1 - x0) >= (y1 - y0)
    sb = p.place_wall(F.make_sideboard(_rng(p), w=round(float(p.rng.uniform(0.9, 1.3)), 2)), tall=False)
    if sb is not None:
        p.place_on(sb, F.make_vase(_rng(p)) if p.rng.random() < 0.6 else F.make_bowl(_rng(p)))
        p.art(center_over=sb)
    if p.rng.random() < 0.6:
        p.place_wall(F.make_bench(_rng(p), w=1.1), tall=False)
    cx, cy = p.room.center
    L = (x1 - x0) if along_x else (y1 - y0)
    p.rug_under(cx, cy, round(L * 0.6, 2), 0.8, 0 if along_x else 90)
    p.corner_plant(tall=True)
    p.corner_plant()
    p.art(count=2)
    p.ceiling_light()
    if L > 4.0:
        p.ceiling_light(cx + (L / 4 if along_x else 0), cy + (0 if along_x else L / 4))


PROGRAMS = {
    "living": furnish_living,
    "bedroom": furnish_bedroom,
    "kitchen": furnish_kitchen,
    "office": furnish_office,
    "hallway": furnish_hallway,
    "living_zone": lambda p: furnish_living(p, loft=True),
    "sleeping_zone": lambda p: furnish_bedroom(p, loft=True),
    "kitchen_zone": lambda p: furnish_kitchen(p, loft=True, dining=False),
    "dining_zone": lambda p: furnish_dining(p, loft=True),
    "work_zone": lambda p: furnish_office(p, loft=True),
}


def furnish(desc: SceneDescription, style, plan: FloorPlan, rng: np.random.Generator, sparse=False) -> None:
    """Furnish every room. ``sparse`` drops optional extras (used when a dense draw
    left a room unreachable)."""
    for room in plan.rooms:
        placer = RoomPlacer(desc, style, plan, room, F.piece_rng(rng))
        placer.sparse = sparse
        PROGRAMS[room.kind](placer)


def add_beams(desc: SceneDescription, style, plan: FloorPlan, rng) -> None:
    """Exposed ceiling beams across the short side of a loft."""
    x0, y0, x1, y1 = plan.bounds
    along_x = (x1 - x0) > (y1 - y0)
    n = int((x1 - x0 if along_x else y1 - y0) / 1.8)
    oid = desc.new_object("beam", "", name="ceiling_beams")
    for k in range(1, n + 1):
        t = (x0 if along_x else y0) + k * (x1 - x0 if along_x else y1 - y0) / (n + 1)
        if along_x:
            desc.add_geom(oid, "box", (0.09, (y1 - y0) / 2, 0.14), (round(t, 3), (y0 + y1) / 2, plan.height - 0.14),
                          material=style.resolve("beam"))
        else:
            desc.add_geom(oid, "box", ((x1 - x0) / 2, 0.09, 0.14), ((x0 + x1) / 2, round(t, 3), plan.height - 0.14),
                          material=style.resolve("beam"))


__all__ = ["furnish", "add_beams", "RoomPlacer", "yaw_quat"]
