"""Furniture and decor archetypes built from MuJoCo primitives.

Each ``make_*`` function draws the proportions of one piece from ``rng`` and returns a
:class:`Piece` in its local frame: x is the width, y the depth with the *front* towards
+y (the back at y = -d/2 goes against a wall), z up from the floor, origin at the centre
of the footprint. Parts name a material *role* (``"wood"``, ``"fabric"``...) that the
scene's style resolves to a concrete material, so the same archetypes serve both scene
families with different looks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Part:
    """One primitive of a furniture piece, in the piece's own frame, with its role (frame, cushion,
    shade...) that picks its material."""
    type: str  # box | cylinder | sphere | ellipsoid | capsule | plane
    size: tuple
    pos: tuple
    role: str
    quat: tuple = (1.0, 0.0, 0.0, 0.0)


@dataclass
class Piece:
    """A furniture piece: category, footprint and height, its parts, whether it blocks navigation and the
    height of a surface things can stand on."""
    category: str
    w: float
    d: float
    h: float
    parts: list = field(default_factory=list)
    blocks: bool = True  # an obstacle for navigation
    top: float | None = None  # height of a surface things can stand on

    def box(self, sx, sy, sz, x, y, z, role):
        """Add a box by *full* extents (sx, sy, sz) centred at (x, y, z)."""
        self.parts.append(Part("box", (sx / 2, sy / 2, sz / 2), (x, y, z), role))

    def cyl(self, r, hz, x, y, z, role):
        """Add an upright cylinder of radius r and full height hz centred at (x, y, z)."""
        self.parts.append(Part("cylinder", (r, hz / 2), (x, y, z), role))

    def ell(self, rx, ry, rz, x, y, z, role):
        self.parts.append(Part("ellipsoid", (rx, ry, rz), (x, y, z), role))

    def sph(self, r, x, y, z, role):
        self.parts.append(Part("sphere", (r,), (x, y, z), role))


def _u(rng, a, b, nd=2):
    return round(float(rng.uniform(a, b)), nd)


def _legs(p: Piece, w, d, h, inset, r, role, square=False):
    for sx in (-1, 1):
        for sy in (-1, 1):
            x, y = sx * (w / 2 - inset), sy * (d / 2 - inset)
            if square:
                p.box(2 * r, 2 * r, h, x, y, h / 2, role)
            else:
                p.cyl(r, h, x, y, h / 2, role)


# --------------------------------------------------------------------------- seating
def make_sofa(rng, w=None, low=False) -> Piece:
    w = w or _u(rng, 1.7, 2.4)
    d = _u(rng, 0.85, 1.0)
    seat = 0.36 if low else 0.42
    back_h = _u(rng, 0.62, 0.72) if low else _u(rng, 0.78, 0.9)
    arm_h = seat + _u(rng, 0.12, 0.22)
    arm = _u(rng, 0.14, 0.24)
    leg = 0.08 if not low else 0.04
    p = Piece("sofa", w, d, back_h)
    _legs(p, w, d, leg, 0.08, 0.025, "wood_dark")
    p.box(w, d, seat - leg - 0.12, 0, 0, leg + (seat - leg - 0.12) / 2, "fabric")  # base
    p.box(w, 0.22, back_h - leg, 0, -d / 2 + 0.11, leg + (back_h - leg) / 2, "fabric")  # back
    for s in (-1, 1):
        p.box(arm, d, arm_h - leg, s * (w / 2 - arm / 2), 0, leg + (arm_h - leg) / 2, "fabric")
    n = 2 if w < 2.0 else 3
    cw = (w - 2 * arm) / n
    for i in range(n):
        x = -w / 2 + arm + cw * (i + 0.5)
        p.box(cw - 0.02, d - 0.26, 0.12, x, 0.11, seat - 0.06, "cushion")
        p.box(cw - 0.04, 0.14, back_h - seat - 0.08, x, -d / 2 + 0.29, seat + (back_h - seat - 0.08) / 2, "cushion")
    for s in (-1, 1):  # throw pillows
        p.box(0.4, 0.12, 0.36, s * (w / 2 - arm - 0.28), -d / 2 + 0.42, seat + 0.2, "fabric_accent")
    p.top = None
    return p


def make_armchair(rng) -> Piece:
    w = _u(rng, 0.78, 0.92)
    d = _u(rng, 0.8, 0.9)
    seat, back_h, arm = 0.42, _u(rng, 0.85, 1.0), 0.14
    p = Piece("armchair", w, d, back_h)
    _legs(p, w, d, 0.12, 0.07, 0.02, "wood_dark")
    p.box(w, d, 0.2, 0, 0, 0.22, "fabric_accent")
    p.box(w, 0.18, back_h - 0.12, 0, -d / 2 + 0.09, 0.12 + (back_h - 0.12) / 2, "fabric_accent")
    for s in (-1, 1):
        p.box(arm, d, 0.5, s * (w / 2 - arm / 2), 0, 0.37, "fabric_accent")
    p.box(w - 2 * arm - 0.02, d - 0.24, 0.1, 0, 0.09, seat - 0.04, "cushion")
    return p


def make_chair(rng, style="wood") -> Piece:
    w, d = _u(rng, 0.42, 0.48), _u(rng, 0.45, 0.52)
    seat, back_h = 0.46, _u(rng, 0.82, 0.95)
    p = Piece("chair", w, d, back_h)
    role = "wood" if style == "wood" else "metal"
    _legs(p, w, d, seat - 0.03, 0.03, 0.018, role, square=True)
    p.box(w, d, 0.04, 0, 0, seat - 0.01, "wood" if style == "wood" else "fabric_accent")
    p.box(w, 0.03, back_h - seat - 0.12, 0, -d / 2 + 0.015, seat + 0.06 + (back_h - seat - 0.12) / 2, role)
    p.box(0.03, 0.03, back_h - seat, -w / 2 + 0.03, -d / 2 + 0.015, seat + (back_h - seat) / 2, role)
    p.box(0.03, 0.03, back_h - seat, w / 2 - 0.03, -d / 2 + 0.015, seat + (back_h - seat) / 2, role)
    return p


def make_office_chair(rng) -> Piece:
    w = d = _u(rng, 0.55, 0.62)
    p = Piece("office_chair", w, d, 1.05)
    p.cyl(w / 2 - 0.02, 0.04, 0, 0, 0.05, "metal")
    p.cyl(0.03, 0.38, 0, 0, 0.26, "metal")
    p.box(0.5, 0.48, 0.08, 0, 0.02, 0.48, "fabric_dark")
    p.box(0.46, 0.06, 0.5, 0, -d / 2 + 0.06, 0.8, "fabric_dark")
    return p


def make_bench(rng, w=None) -> Piece:
    w = w or _u(rng, 1.2, 1.8)
    d = _u(rng, 0.36, 0.42)
    p = Piece("bench", w, d, 0.45)
    for s in (-1, 1):
        p.box(0.05, d - 0.04, 0.41, s * (w / 2 - 0.12), 0, 0.205, "metal")
    p.box(w, d, 0.05, 0, 0, 0.435, "wood")
    return p


def make_stool(rng) -> Piece:
    r = _u(rng, 0.17, 0.2)
    h = _u(rng, 0.64, 0.72)
    p = Piece("stool", 2 * r, 2 * r, h)
    p.cyl(0.02, h - 0.05, 0, 0, (h - 0.05) / 2, "metal")
    p.cyl(r * 0.8, 0.02, 0, 0, 0.01, "metal")
    p.cyl(r, 0.05, 0, 0, h - 0.025, "wood")
    return p


# ---------------------------------------------------------------------------- tables
def make_coffee_table(rng, round_top=False) -> Piece:
    if round_top:
        r = _u(rng, 0.38, 0.5)
        p = Piece("coffee_table", 2 * r, 2 * r, 0.42, top=0.42)
        p.cyl(r, 0.04, 0, 0, 0.40, "wood")
        p.cyl(0.06, 0.38, 0, 0, 0.19, "metal")
        p.cyl(r * 0.55, 0.02, 0, 0, 0.01, "metal")
        return p
    w, d, h = _u(rng, 1.0, 1.3), _u(rng, 0.55, 0.7), _u(rng, 0.38, 0.45)
    p = Piece("coffee_table", w, d, h, top=h)
    p.box(w, d, 0.05, 0, 0, h - 0.025, "wood")
    _legs(p, w, d, h - 0.05, 0.06, 0.025, "wood", square=True)
    p.box(w - 0.14, d - 0.14, 0.025, 0, 0, 0.14, "wood")  # lower shelf
    return p


def make_dining_table(rng, w=None, legs="wood") -> Piece:
    w = w or _u(rng, 1.4, 1.9)
    d, h = _u(rng, 0.85, 1.0), 0.75
    p = Piece("dining_table", w, d, h, top=h)
    p.box(w, d, 0.05, 0, 0, h - 0.025, "wood")
    if legs == "trestle":
        for s in (-1, 1):
            p.box(0.06, d - 0.2, h - 0.05, s * (w / 2 - 0.2), 0, (h - 0.05) / 2, "metal")
    else:
        _legs(p, w, d, h - 0.05, 0.07, 0.035, legs, square=True)
    return p


def make_side_table(rng) -> Piece:
    r = _u(rng, 0.2, 0.27)
    h = _u(rng, 0.5, 0.6)
    p = Piece("side_table", 2 * r, 2 * r, h, top=h)
    p.cyl(r, 0.03, 0, 0, h - 0.015, "wood")
    p.cyl(0.025, h - 0.03, 0, 0, (h - 0.03) / 2, "metal")
    p.cyl(r * 0.6, 0.02, 0, 0, 0.01, "metal")
    return p


def make_desk(rng) -> Piece:
    w, d, h = _u(rng, 1.2, 1.6), _u(rng, 0.6, 0.72), 0.75
    p = Piece("desk", w, d, 1.2, top=h)
    p.box(w, d, 0.04, 0, 0, h - 0.02, "wood")
    p.box(0.04, d - 0.04, h - 0.04, -w / 2 + 0.03, 0, (h - 0.04) / 2, "wood")
    p.box(0.42, d - 0.04, h - 0.04, w / 2 - 0.23, 0, (h - 0.04) / 2, "wood")  # drawer unit
    for k in range(3):
        p.box(0.36, 0.01, 0.2, w / 2 - 0.23, d / 2 - 0.015, 0.13 + 0.23 * k, "wood_dark")
    # monitor, keyboard
    p.box(0.6, 0.03, 0.36, -0.1, -d / 2 + 0.16, h + 0.3, "black")
    p.box(0.56, 0.005, 0.32, -0.1, -d / 2 + 0.178, h + 0.3, "screen")
    p.box(0.05, 0.05, 0.14, -0.1, -d / 2 + 0.13, h + 0.07, "black")
    p.box(0.42, 0.14, 0.02, -0.1, 0.05, h + 0.01, "black")
    return p


# ----------------------------------------------------------------------------- storage
def make_bookshelf(rng, w=None, open_metal=False) -> Piece:
    w = w or _u(rng, 0.8, 1.2)
    d, h = _u(rng, 0.3, 0.36), _u(rng, 1.75, 2.05)
    frame = "metal" if open_metal else "wood"
    p = Piece("shelving" if open_metal else "bookshelf", w, d, h)
    n = int(rng.integers(4, 6))
    t = 0.03
    if open_metal:
        for sx in (-1, 1):
            for sy in (-1, 1):
                p.box(0.03, 0.03, h, sx * (w / 2 - 0.015), sy * (d / 2 - 0.015), h / 2, "metal")
    else:
        for s in (-1, 1):
            p.box(t, d, h, s * (w / 2 - t / 2), 0, h / 2, frame)
        p.box(w, 0.01, h, 0, -d / 2 + 0.005, h / 2, "wood_dark")
    gap = (h - 0.08) / n
    for k in range(n + 1):
        z = 0.04 + k * gap
        p.box(w - (0 if open_metal else 2 * t), d - 0.01, t, 0, 0.005, z, "wood" if open_metal else frame)
        if k < n:
            fill = float(rng.uniform(0.45, 0.95))
            bh = min(gap - 0.06, float(rng.uniform(0.2, 0.28)))
            bw = (w - 2 * t - 0.04) * fill
            x0 = -w / 2 + t + 0.02 + bw / 2 + float(rng.uniform(0, (w - 2 * t - 0.04) * (1 - fill)))
            role = "books" if rng.random() < 0.8 or k == 0 else "ceramic"
            if role == "books":
                p.box(bw, d - 0.08, bh, x0, 0.0, z + t / 2 + bh / 2, "books")
            else:
                p.cyl(0.06, 0.18, x0, 0.0, z + t / 2 + 0.09, "ceramic")
    return p


def make_wardrobe(rng) -> Piece:
    w, d, h = _u(rng, 1.0, 1.6), _u(rng, 0.55, 0.62), _u(rng, 1.95, 2.2)
    p = Piece("wardrobe", w, d, h)
    p.box(w, d, h - 0.06, 0, 0, 0.06 + (h - 0.06) / 2, "wood_light")
    p.box(w - 0.04, d - 0.04, 0.06, 0, 0, 0.03, "wood_dark")
    p.box(0.006, 0.01, h - 0.16, 0, d / 2 + 0.003, h / 2 + 0.03, "wood_dark")
    for s in (-1, 1):
        p.box(0.02, 0.03, 0.3, s * 0.05, d / 2 + 0.015, 1.05, "metal")
    return p


def make_nightstand(rng) -> Piece:
    w, d, h = _u(rng, 0.42, 0.52), _u(rng, 0.36, 0.42), _u(rng, 0.5, 0.6)
    p = Piece("nightstand", w, d, h, top=h)
    p.box(w, d, h - 0.08, 0, 0, 0.08 + (h - 0.08) / 2, "wood")
    _legs(p, w, d, 0.08, 0.04, 0.015, "wood_dark")
    p.box(w - 0.06, 0.01, 0.004, 0, d / 2 + 0.005, h * 0.6, "wood_dark")
    p.box(0.08, 0.02, 0.015, 0, d / 2 + 0.01, h * 0.75, "metal")
    return p


def make_sideboard(rng, w=None) -> Piece:
    w = w or _u(rng, 1.2, 1.8)
    d, h = _u(rng, 0.4, 0.48), _u(rng, 0.55, 0.8)
    p = Piece("sideboard", w, d, h, top=h)
    p.box(w, d, h - 0.12, 0, 0, 0.12 + (h - 0.12) / 2, "wood")
    _legs(p, w, d, 0.12, 0.05, 0.02, "metal")
    n = 3 if w > 1.4 else 2
    for k in range(1, n):
        p.box(0.006, 0.01, h - 0.16, -w / 2 + k * w / n, d / 2 + 0.003, 0.12 + (h - 0.12) / 2, "wood_dark")
    return p


def make_tv_cabinet(rng) -> Piece:
    p = make_sideboard(rng, w=_u(rng, 1.4, 1.9))
    p.category = "tv_cabinet"
    p.h = round(min(p.h, 0.55), 2)
    p.parts = []
    w, d, h = p.w, p.d, p.h
    p.box(w, d, h - 0.1, 0, 0, 0.1 + (h - 0.1) / 2, "wood")
    _legs(p, w, d, 0.1, 0.05, 0.02, "metal")
    p.top = h
    return p


def make_tv(rng, w_max=1.4) -> Piece:
    w = min(w_max, _u(rng, 1.0, 1.4))
    hh = round(w * 9 / 16, 2)
    p = Piece("tv", w, 0.25, hh + 0.1, blocks=False)
    p.box(0.25, 0.2, 0.02, 0, 0, 0.01, "black")
    p.box(0.05, 0.04, 0.1, 0, -0.03, 0.06, "black")
    p.box(w, 0.04, hh, 0, -0.02, 0.1 + hh / 2, "black")
    p.box(w - 0.03, 0.005, hh - 0.03, 0, 0.0025, 0.1 + hh / 2, "screen")
    return p


def make_fridge(rng) -> Piece:
    w, d, h = _u(rng, 0.65, 0.75), 0.66, _u(rng, 1.75, 1.9)
    p = Piece("fridge", w, d, h)
    p.box(w, d, h, 0, 0, h / 2, "appliance")
    p.box(w - 0.02, 0.01, 0.006, 0, d / 2 + 0.005, h * 0.62, "black")
    p.box(0.025, 0.03, 0.45, w / 2 - 0.07, d / 2 + 0.015, h * 0.8, "metal")
    p.box(0.025, 0.03, 0.35, w / 2 - 0.07, d / 2 + 0.015, h * 0.4, "metal")
    return p


def make_kitchen_counter(rng, w=None, uppers=True) -> Piece:
    w = w or _u(rng, 1.8, 3.0)
    d, h = 0.62, 0.9
    p = Piece("kitchen_counter", w, d, 2.2 if uppers else h, top=h)
    p.box(w, d - 0.04, h - 0.1, 0, -0.02, 0.1 + (h - 0.1) / 2, "cabinet")
    p.box(w - 0.02, d - 0.1, 0.1, 0, -0.05, 0.05, "black")  # kick plate
    p.box(w, d, 0.04, 0, 0, h - 0.02, "marble")
    n = max(2, int(w / 0.6))
    for k in range(1, n):
        p.box(0.006, 0.01, h - 0.16, -w / 2 + k * w / n, d / 2 - 0.035, 0.1 + (h - 0.14) / 2, "cabinet_dark")
    for k in range(n):
        p.box(0.14, 0.02, 0.015, -w / 2 + (k + 0.5) * w / n, d / 2 - 0.03, h - 0.1, "metal")
    sx = float(rng.uniform(-w / 2 + 0.5, w / 2 - 0.5))
    p.box(0.5, 0.38, 0.012, sx, 0.02, h + 0.001, "metal")  # sink
    p.cyl(0.015, 0.3, sx, -d / 2 + 0.1, h + 0.15, "metal")
    hob = -w / 2 + 0.4 if sx > 0 else w / 2 - 0.4
    p.box(0.6, 0.5, 0.01, hob, 0.0, h + 0.005, "black")
    for dx in (-0.14, 0.14):
        for dy in (-0.11, 0.11):
            p.cyl(0.08, 0.004, hob + dx, dy, h + 0.011, "metal_dark")
    if uppers:
        p.box(w, 0.35, 0.7, 0, -d / 2 + 0.175, 1.85, "cabinet")
        for k in range(1, n):
            p.box(0.006, 0.01, 0.66, -w / 2 + k * w / n, -d / 2 + 0.355, 1.85, "cabinet_dark")
        p.box(w, 0.01, 0.55, 0, -d / 2 + 0.005, 1.2, "tiles_splash")  # splashback
    return p


def make_kitchen_island(rng) -> Piece:
    w, d, h = _u(rng, 1.6, 2.4), _u(rng, 0.8, 1.0), 0.92
    p = Piece("kitchen_island", w, d, h, top=h)
    p.box(w - 0.1, d - 0.3, h - 0.04, 0, -0.1, (h - 0.04) / 2, "cabinet")
    p.box(w, d, 0.05, 0, 0, h - 0.025, "marble")
    return p


# ------------------------------------------------------------------------- beds, lamps
def make_bed(rng, low=False) -> Piece:
    w = _u(rng, 1.4, 1.8)
    d = _u(rng, 2.0, 2.15)
    frame_h = 0.18 if low else 0.3
    p = Piece("bed", w, d, 1.1)
    p.box(w, d - 0.06, frame_h, 0, 0.03, frame_h / 2, "wood")
    mh = 0.24
    p.box(w - 0.06, d - 0.12, mh, 0, 0.04, frame_h + mh / 2, "white_fabric")
    cover = (d - 0.12) * 0.68
    p.box(w - 0.02, cover, 0.06, 0, d / 2 - 0.04 - cover / 2, frame_h + mh + 0.01, "bedding")
    p.box(w + 0.0, 0.02, 0.3, 0, d / 2 - 0.04 - cover, frame_h + mh - 0.12, "bedding")
    hb = _u(rng, 0.95, 1.25) if not low else 0.8
    p.box(w + 0.04, 0.08, hb, 0, -d / 2 + 0.04, hb / 2, "headboard")
    for s in (-1, 1):
        p.box(w / 2 - 0.14, 0.3, 0.14, s * (w / 4), -d / 2 + 0.3, frame_h + mh + 0.07, "pillow")
    p.box(w - 0.3, 0.22, 0.12, 0, -d / 2 + 0.55, frame_h + mh + 0.05, "fabric_accent")
    p.h = hb
    return p


def make_floor_lamp(rng) -> Piece:
    h = _u(rng, 1.45, 1.7)
    r = _u(rng, 0.17, 0.23)
    p = Piece("lamp", 2 * r, 2 * r, h)
    p.cyl(0.13, 0.025, 0, 0, 0.0125, "metal_dark")
    p.cyl(0.012, h - 0.3, 0, 0, (h - 0.3) / 2, "metal_dark")
    p.cyl(r, 0.32, 0, 0, h - 0.16, "glow")
    return p


def make_table_lamp(rng) -> Piece:
    r = _u(rng, 0.11, 0.15)
    p = Piece("lamp", 2 * r, 2 * r, 0.5, blocks=False)
    p.ell(0.08, 0.08, 0.12, 0, 0, 0.12, "ceramic")
    p.cyl(0.01, 0.12, 0, 0, 0.28, "metal")
    p.cyl(r, 0.2, 0, 0, 0.42, "glow")
    return p


def make_ceiling_light(rng, pendant=False, drop=0.0) -> Piece:
    p = Piece("ceiling_light", 0.4, 0.4, 0.1, blocks=False)
    if pendant:
        # z is measured downward from the ceiling by the placer (negative heights)
        p.cyl(0.006, drop, 0, 0, -drop / 2, "black")
        p.cyl(0.2, 0.22, 0, 0, -drop - 0.08, "metal_dark")
        p.cyl(0.16, 0.02, 0, 0, -drop - 0.2, "glow")
    else:
        p.cyl(0.22, 0.06, 0, 0, -0.03, "glow")
        p.cyl(0.24, 0.02, 0, 0, -0.01, "white")
    return p


# ------------------------------------------------------------------------------- decor
def make_plant(rng, tall=None) -> Piece:
    tall = bool(rng.random() < 0.5) if tall is None else tall
    pot_r = _u(rng, 0.14, 0.2) if tall else _u(rng, 0.1, 0.15)
    pot_h = _u(rng, 0.28, 0.4) if tall else _u(rng, 0.2, 0.3)
    h = _u(rng, 1.2, 1.7) if tall else _u(rng, 0.55, 0.85)
    p = Piece("plant", 2 * pot_r + 0.2, 2 * pot_r + 0.2, h)
    p.cyl(pot_r, pot_h, 0, 0, pot_h / 2, "pot")
    p.cyl(pot_r - 0.015, 0.01, 0, 0, pot_h - 0.005, "soil")
    n = int(rng.integers(3, 6))
    if tall:
        p.cyl(0.015, h - pot_h - 0.2, 0, 0, pot_h + (h - pot_h - 0.2) / 2, "wood_dark")
    for k in range(n):
        z = pot_h + (h - pot_h) * (0.45 + 0.5 * k / max(1, n - 1))
        r = (0.26 if tall else 0.2) * float(rng.uniform(0.6, 1.0))
        dx, dy = (float(v) for v in rng.uniform(-0.08, 0.08, 2))
        p.ell(r, r * float(rng.uniform(0.8, 1.1)), r * 0.75, dx, dy, min(z, h - r * 0.75), "leaf" if k % 2 else "leaf2")
    return p


def make_rug(rng, w, d) -> Piece:
    p = Piece("rug", w, d, 0.012, blocks=False)
    p.box(w, d, 0.012, 0, 0, 0.006, "rug")
    return p


def make_wall_art(rng, w=None, h=None, frame="frame") -> Piece:
    w = w or _u(rng, 0.5, 1.1)
    h = h or round(w * float(rng.choice([0.7, 0.8, 1.0, 1.25])), 2)
    p = Piece("wall_art", w, 0.04, h, blocks=False)
    t = 0.035
    p.box(w, 0.03, h, 0, -0.005, 0, frame)  # centred at z = 0: the placer sets the height
    p.parts.append(Part("plane", ((w - 2 * t) / 2, (h - 2 * t) / 2, 1.0), (0, 0.0115, 0), "art"))
    return p


def make_vase(rng) -> Piece:
    r = _u(rng, 0.05, 0.09)
    h = _u(rng, 0.18, 0.34)
    p = Piece("decor", 2 * r, 2 * r, h, blocks=False)
    p.ell(r, r, h / 2, 0, 0, h / 2, "ceramic_accent")
    if rng.random() < 0.6:
        for k in range(3):
            p.sph(0.05, (k - 1) * 0.04, 0.0, h + 0.04 + 0.02 * (k % 2), "flower")
    return p


def make_book_stack(rng) -> Piece:
    p = Piece("decor", 0.26, 0.2, 0.12, blocks=False)
    z = 0.0
    for _ in range(int(rng.integers(2, 4))):
        t = float(rng.uniform(0.025, 0.045))
        p.box(float(rng.uniform(0.18, 0.26)), float(rng.uniform(0.14, 0.2)), t, 0, 0, z + t / 2, "books")
        z += t
    p.h = round(z, 3)
    return p


def make_bowl(rng) -> Piece:
    r = _u(rng, 0.12, 0.18)
    p = Piece("decor", 2 * r, 2 * r, 0.1, blocks=False)
    p.ell(r, r, 0.06, 0, 0, 0.05, "ceramic_accent")
    for k in range(3):
        p.sph(0.035, (k - 1) * 0.05, 0.01 * k, 0.1, "fruit")
    return p


def make_curtain(rng, h) -> Piece:
    w = _u(rng, 0.3, 0.45)
    p = Piece("curtain", w, 0.1, h, blocks=True)
    folds = 3
    for k in range(folds):
        p.box(w / folds + 0.02, 0.06, h, -w / 2 + (k + 0.5) * w / folds, 0.02 * (k % 2), h / 2, "curtain")
    return p


ARCHETYPES = {
    "sofa": make_sofa,
    "armchair": make_armchair,
    "chair": make_chair,
    "office_chair": make_office_chair,
    "bench": make_bench,
    "stool": make_stool,
    "coffee_table": make_coffee_table,
    "dining_table": make_dining_table,
    "side_table": make_side_table,
    "desk": make_desk,
    "bookshelf": make_bookshelf,
    "wardrobe": make_wardrobe,
    "nightstand": make_nightstand,
    "sideboard": make_sideboard,
    "tv_cabinet": make_tv_cabinet,
    "tv": make_tv,
    "fridge": make_fridge,
    "kitchen_counter": make_kitchen_counter,
    "kitchen_island": make_kitchen_island,
    "bed": make_bed,
    "floor_lamp": make_floor_lamp,
    "table_lamp": make_table_lamp,
    "ceiling_light": make_ceiling_light,
    "plant": make_plant,
    "rug": make_rug,
    "wall_art": make_wall_art,
    "vase": make_vase,
    "book_stack": make_book_stack,
    "bowl": make_bowl,
    "curtain": make_curtain,
}


def rotate_local(x: float, y: float, yaw_deg: int) -> tuple[float, float]:
    """Rotate a local (x, y) by a multiple of 90 degrees (exact)."""
    k = (int(round(yaw_deg / 90.0))) % 4
    return ((x, y), (-y, x), (-x, -y), (y, -x))[k]


def footprint_extent(piece: Piece, yaw_deg: int) -> tuple[float, float]:
    k = (int(round(yaw_deg / 90.0))) % 4
    return (piece.w, piece.d) if k % 2 == 0 else (piece.d, piece.w)


def piece_rng(rng: np.random.Generator) -> np.random.Generator:
    """A child generator, so that one piece's draws never shift the next piece's."""
    return np.random.default_rng(int(rng.integers(0, 2**31 - 1)))
