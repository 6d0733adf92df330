"""Walls (with doorways and windows cut out), floors, ceilings, window and door frames."""

from __future__ import annotations

from .geometry import DOWN_QUAT, SceneDescription, wall_plane_quat
from .layout import WALL_T, FloorPlan, Room, holes_on_line, room_side_of

SKIN_OFFSET = WALL_T / 2 + 0.002  # wall coverings sit just in front of the wall core
SKIRT_H = 0.08
# MuJoCo draws a plane as a grid with this spacing: fine grids cost render time,
# coarse ones make per-vertex lighting flat. 0.5 m measured as a good balance.
PLANE_GRID = 0.5


def _pieces(a: float, b: float, height: float, ops, wins):
    """Split [a, b] on a wall line into vertical pieces (s, e, z0, z1)."""
    cuts = {a, b}
    for o in ops:
        cuts.update((min(max(o.a, a), b), min(max(o.b, a), b)))
    for w in wins:
        cuts.update((min(max(w.a, a), b), min(max(w.b, a), b)))
    cuts = sorted(cuts)
    out = []
    for s, e in zip(cuts[:-1], cuts[1:]):
        if e - s < 1e-6:
            continue
        m = (s + e) / 2
        op = next((o for o in ops if o.a <= m <= o.b), None)
        win = next((w for w in wins if w.a <= m <= w.b), None)
        if op is not None:
            if op.height < height - 1e-6:
                out.append((s, e, op.height, height))
        elif win is not None:
            out.append((s, e, 0.0, win.sill))
            out.append((s, e, win.top, height))
        else:
            out.append((s, e, 0.0, height))
    return out


def _line_box(axis, coord, s, e, z0, z1, thick, offset=0.0):
    """Box (half sizes, centre) along a wall line, offset perpendicular to it."""
    L, H = e - s, z1 - z0
    c = (s + e) / 2
    if axis == "x":
        return (L / 2, thick / 2, H / 2), (c, coord + offset, (z0 + z1) / 2)
    return (thick / 2, L / 2, H / 2), (coord + offset, c, (z0 + z1) / 2)


def build_structure(desc: SceneDescription, plan: FloorPlan, style, wall_mats: dict, floor_mats: dict) -> None:
    H = plan.height
    # -- wall cores, one object per wall line ----------------------------------------------
    for wl in plan.walls:
        ops, wins = holes_on_line(plan, wl.axis, wl.coord)
        adj = [r.name for r in plan.rooms if room_side_of(r, wl.axis, wl.coord) is not None
               and _overlap(r, wl.axis, wl.a, wl.b)]
        oid = desc.new_object("wall", adj[0] if len(adj) == 1 else "", name=f"wall_{wl.axis}{wl.coord}_{wl.a}")
        for s, e, z0, z1 in _pieces(wl.a, wl.b, H, ops, wins):
            s2 = s - WALL_T / 2 if abs(s - wl.a) < 1e-6 else s
            e2 = e + WALL_T / 2 if abs(e - wl.b) < 1e-6 else e
            size, pos = _line_box(wl.axis, wl.coord, s2, e2, z0, z1, WALL_T)
            desc.add_geom(oid, "box", size, pos, material=style.resolve("wall_core"))
        # -- coverings (skins) and skirting on each room side of the line ------------------
        for room in plan.rooms:
            side = room_side_of(room, wl.axis, wl.coord)
            if side is None:
                continue
            x0, y0, x1, y1 = room.rect
            lo, hi = (x0, x1) if wl.axis == "x" else (y0, y1)
            s0, e0 = max(lo, wl.a), min(hi, wl.b)
            if e0 - s0 < 1e-3:
                continue
            sk = desc.new_object("wall", room.name, name=f"wall_{room.name}_{wl.axis}{wl.coord}_{s0}")
            # the covering faces into the room: normal yaw
            if wl.axis == "x":
                nyaw = 90.0 if side > 0 else -90.0
            else:
                nyaw = 0.0 if side > 0 else 180.0
            q = wall_plane_quat(nyaw)
            for s, e, z0, z1 in _pieces(s0, e0, H, ops, wins):
                L, h = e - s, z1 - z0
                c = (s + e) / 2
                off = side * SKIN_OFFSET
                pos = (c, wl.coord + off, (z0 + z1) / 2) if wl.axis == "x" else (wl.coord + off, c, (z0 + z1) / 2)
                desc.add_geom(sk, "plane", (L / 2, h / 2, PLANE_GRID), pos, q, material=wall_mats[room.name])
                if z0 < 1e-6:
                    size, pos = _line_box(wl.axis, wl.coord, s, e, 0.0, SKIRT_H, 0.016, side * (WALL_T / 2 + 0.008))
                    desc.add_geom(sk, "box", size, pos, material=style.resolve("skirting"))
        # -- window panes and frames -------------------------------------------------------
    for w in plan.windows:
        room = plan.room(w.room)
        oid = desc.new_object("window", room.name, name=f"window_{room.name}_{w.a}")
        c, L, h = (w.a + w.b) / 2, w.b - w.a, w.top - w.sill
        zc = (w.sill + w.top) / 2
        if w.axis == "x":
            nyaw = 90.0 if w.inward > 0 else -90.0
            pos = (c, w.coord, zc)
        else:
            nyaw = 0.0 if w.inward > 0 else 180.0
            pos = (w.coord, c, zc)
        desc.add_geom(oid, "plane", (L / 2, h / 2, PLANE_GRID), pos, wall_plane_quat(nyaw), material=style.resolve("window"))
        fr, depth = 0.05, WALL_T + 0.03
        fm = style.resolve("window_frame")
        for s, e, z0, z1 in ((w.a, w.a + fr, w.sill, w.top), (w.b - fr, w.b, w.sill, w.top),
                             (w.a, w.b, w.sill, w.sill + fr), (w.a, w.b, w.top - fr, w.top)):
            size, p = _line_box(w.axis, w.coord, s, e, z0, z1, depth)
            desc.add_geom(oid, "box", size, p, material=fm)
        cols, rows = w.grid
        mt = 0.025 if cols > 2 else 0.04
        for k in range(1, cols):
            t = w.a + L * k / cols
            size, p = _line_box(w.axis, w.coord, t - mt / 2, t + mt / 2, w.sill, w.top, 0.03, w.inward * 0.01)
            desc.add_geom(oid, "box", size, p, material=fm)
        for k in range(1, rows):
            z = w.sill + h * k / rows
            size, p = _line_box(w.axis, w.coord, w.a, w.b, z - mt / 2, z + mt / 2, 0.03, w.inward * 0.01)
            desc.add_geom(oid, "box", size, p, material=fm)
        if plan.family == "apartments":  # a sill board
            size, p = _line_box(w.axis, w.coord, w.a - 0.05, w.b + 0.05, w.sill - 0.03, w.sill, WALL_T + 0.12,
                                w.inward * 0.06)
            desc.add_geom(oid, "box", size, p, material=fm)
    # -- door frames -----------------------------------------------------------------------
    for o in plan.openings:
        if not o.framed:
            continue
        oid = desc.new_object("door_frame", "", name=f"door_{o.rooms[0]}_{o.rooms[1]}")
        fm = style.resolve("door_frame")
        depth = WALL_T + 0.04
        for s, e, z0, z1 in ((o.a - 0.05, o.a, 0.0, o.height), (o.b, o.b + 0.05, 0.0, o.height),
                             (o.a - 0.05, o.b + 0.05, o.height, o.height + 0.05)):
            size, p = _line_box(o.axis, o.coord, s, e, z0, min(z1, H - 0.001), depth)
            desc.add_geom(oid, "box", size, p, material=fm)
    # -- floors and ceilings ---------------------------------------------------------------
    for room in plan.rooms:
        x0, y0, x1, y1 = room.line_rect
        cx, cy, hx, hy = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
        f = desc.new_object("floor", room.name, name=f"floor_{room.name}")
        desc.add_geom(f, "plane", (hx, hy, PLANE_GRID), (cx, cy, 0.0), material=floor_mats[room.name])
        c = desc.new_object("ceiling", room.name, name=f"ceiling_{room.name}")
        desc.add_geom(c, "plane", (hx, hy, PLANE_GRID), (cx, cy, H), DOWN_QUAT, material=style.resolve("ceiling"))


def _overlap(room: Room, axis: str, a: float, b: float) -> bool:
    x0, y0, x1, y1 = room.line_rect
    lo, hi = (x0, x1) if axis == "x" else (y0, y1)
    return min(hi, b) - max(lo, a) > 1e-3
