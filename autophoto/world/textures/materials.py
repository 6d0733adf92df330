"""The repeating surface materials (woods, cloth, tiles, carpets, wallpapers, concrete, plaster,
marble, metal): each kind's recipe sampler and renderer (see :mod:`autophoto.world.textures`)."""

from __future__ import annotations

import math
import numbers

import numpy as np

from ._core import (
    BRICKS,
    CARPETS,
    CONCRETES,
    FABRICS,
    MARBLES,
    METALS,
    PLASTERS,
    TILES,
    WALLPAPERS,
    WOODS,
    Params,
    blob,
    clip01,
    fbm,
    jittered,
    lerp,
    level_dist_px,
    line_dist,
    lum,
    mix,
    oriented,
    pick_one,
    shaded,
    smoothstep,
    spectral_noise,
    uv_grid,
    wrap_blur,
)


def sample_wood(rng, base, acc, cols):
    if base is None:
        base = jittered(rng, pick_one(rng, list(WOODS.values())), 0.04)
    if acc is None:
        b = np.asarray(base)
        acc = clip01(b * 0.62 * np.array([1.0, 0.93, 0.85])).tolist()
    planks = bool(rng.random() < 0.6)
    return {
        "base": base,
        "accent": acc,
        "planks": planks,
        "rows": int(rng.integers(4, 8)),
        "joints": int(rng.integers(1, 3)),
        "rings": int(rng.integers(3, 7)) if planks else int(rng.integers(7, 15)),
        "warp": float(rng.uniform(0.4, 1.2)) if planks else float(rng.uniform(0.6, 1.5)),
        "contrast": float(rng.uniform(0.35, 0.6)),
        "tone_var": float(rng.uniform(0.04, 0.1)),
    }


def sample_fabric(rng, base, acc, cols):
    if base is None:
        base = jittered(rng, pick_one(rng, FABRICS), 0.03)
    if acc is None:
        if rng.random() < 0.5:
            acc = jittered(rng, pick_one(rng, FABRICS), 0.03)
        else:
            acc = shaded(base, 0.55) if lum(base) > 0.45 else mix(base, (1, 1, 1), 0.55)
    pattern = str(pick_one(rng, ("plain", "plain", "stripes", "check")))
    return {
        "base": base,
        "accent": acc,
        "pattern": pattern,
        "weave": str(pick_one(rng, ("plain", "twill"))),
        "threads": int(rng.integers(10, 17)) * 4,
        "stripes": int(rng.integers(2, 7)),
        "stripe_width": float(rng.uniform(0.15, 0.5)),
        "mottle": float(rng.uniform(0.02, 0.05)),
    }


def sample_tiles(rng, base, acc, cols):
    t_base, t_grout = pick_one(rng, TILES)
    if base is None:
        base = jittered(rng, t_base, 0.02)
    if acc is None:
        acc = jittered(rng, t_grout, 0.02) if base is not None else list(t_grout)
        if abs(lum(acc) - lum(base)) < 0.08:
            acc = shaded(base, 0.7) if lum(base) > 0.5 else mix(base, (1, 1, 1), 0.6)
    checker = bool(rng.random() < 0.2)
    alt = shaded(base, 0.25) if lum(base) > 0.5 else mix(base, (0.95, 0.95, 0.93), 0.85)
    count = int(rng.integers(1, 5)) * 2 if checker else int(rng.integers(2, 9))
    return {
        "base": base,
        "accent": acc,
        "alt": alt,
        "count": count,
        "grout": float(rng.uniform(0.02, 0.05)),
        "variation": float(rng.uniform(0.02, 0.06)),
        "checker": checker,
    }


def sample_carpet(rng, base, acc, cols):
    c_base, c_acc = pick_one(rng, CARPETS)
    if base is None:
        base = jittered(rng, c_base, 0.03)
    if acc is None:
        acc = jittered(rng, c_acc, 0.03)
    return {
        "base": base,
        "accent": acc,
        "pattern": str(pick_one(rng, ("plain", "border", "persian"))),
        "pile": float(rng.uniform(0.05, 0.09)),
        "mottle": float(rng.uniform(0.03, 0.08)),
        "border": float(rng.uniform(0.07, 0.13)),
    }


def sample_wallpaper(rng, base, acc, cols):
    if base is None:
        base = jittered(rng, pick_one(rng, WALLPAPERS), 0.02)
    if acc is None:
        if rng.random() < 0.6:
            acc = shaded(base, 0.72) if lum(base) > 0.5 else mix(base, (1, 1, 1), 0.4)
        else:
            acc = mix(base, pick_one(rng, ((0.85, 0.75, 0.5), (1, 1, 1), (0.45, 0.5, 0.45))), 0.6)
        if abs(lum(acc) - lum(base)) < 0.12:
            acc = shaded(base, 0.72)
    style = str(pick_one(rng, ("stripes", "damask", "diamonds", "dots")))
    repeats = {"stripes": (3, 7), "damask": (3, 6), "diamonds": (3, 7), "dots": (5, 11)}[style]
    return {
        "base": base,
        "accent": acc,
        "style": style,
        "repeats": int(rng.integers(*repeats)),
        "contrast": float(rng.uniform(0.35, 0.6)),
    }


def sample_brick(rng, base, acc, cols):
    b_base, b_mortar = pick_one(rng, BRICKS)
    if base is None:
        base = jittered(rng, b_base, 0.03)
    if acc is None:
        acc = jittered(rng, b_mortar, 0.02)
    return {"base": base, "accent": acc, "courses": int(rng.integers(6, 13)), "per_course": int(rng.integers(2, 5)),
            "mortar": float(rng.uniform(0.06, 0.14)), "variation": float(rng.uniform(0.03, 0.12)),
            "painted": bool(rng.random() < 0.5)}


def sample_concrete(rng, base, acc, cols):
    if base is None:
        base = jittered(rng, pick_one(rng, CONCRETES), 0.03)
    return {"base": base, "blotch": float(rng.uniform(0.04, 0.09)), "pores": float(rng.uniform(0.2, 0.7))}


def sample_plaster(rng, base, acc, cols):
    if base is None:
        base = jittered(rng, pick_one(rng, PLASTERS), 0.015)
    return {"base": base, "blotch": float(rng.uniform(0.015, 0.04)), "trowel": float(rng.uniform(0.01, 0.03))}


def sample_marble(rng, base, acc, cols):
    m_base, m_acc = pick_one(rng, MARBLES)
    if base is None:
        base = jittered(rng, m_base, 0.01)
    if acc is None:
        acc = jittered(rng, m_acc, 0.02) if base is not None else list(m_acc)
    direction = pick_one(rng, ([1, 1], [1, -1], [2, 1], [1, 2], [2, -1], [1, 0], [0, 1]))
    return {
        "base": base,
        "accent": acc,
        "veins": int(rng.integers(1, 3)),
        "direction": list(direction),
        "turbulence": float(rng.uniform(0.35, 0.8)),
        "width": float(rng.uniform(0.004, 0.01)),
        "strength": float(rng.uniform(0.55, 0.85)),
    }


def sample_metal(rng, base, acc, cols):
    if base is None:
        base = jittered(rng, pick_one(rng, METALS), 0.02)
    return {
        "base": base,
        "streak": float(rng.uniform(0.03, 0.07)),
        "direction": str(pick_one(rng, ("horizontal", "vertical"))),
        "sheen": float(rng.uniform(0.03, 0.07)),
    }


def render_wood(q: Params, S: int, rng: np.random.Generator) -> np.ndarray:
    base, acc = q.color("base"), q.color("accent")
    planks = q.bool("planks")
    rows, joints = q.int("rows", 1, 16), q.int("joints", 1, 4)
    rings = q.int("rings", 1, 64)
    warp, contrast = q.float("warp", 0.0, 10.0), q.float("contrast", 0.0, 1.0)
    tone_var = q.float("tone_var", 0.0, 0.5)
    x, y = uv_grid(S)
    px = S / 128.0
    xi = np.arange(S)
    if planks:
        yr = y * rows + 0.5  # the tile edge runs through the middle of a plank row
        row = np.floor(yr).astype(np.int64) % rows  # (S, 1)
        # evenly spread, jittered end joints; every row gets its own offset (staggered)
        jit = (rng.random((rows, joints)) - 0.5) * (0.5 / joints)
        jpos = np.sort((rng.random((rows, 1)) + np.arange(joints)[None, :] / joints + jit) % 1.0, axis=1)
        jrow = jpos[row[:, 0]][:, None, :]  # (S, 1, J)
        cnt = (x[:, :, None] >= jrow).sum(-1)  # (S, S)
        board = row * joints + cnt % joints
        nb = rows * joints
        dx = np.abs(x[:, :, None] - jrow)
        dx = np.minimum(dx, 1.0 - dx).min(-1) * S  # px to the nearest end joint
        dy = np.broadcast_to(line_dist(yr, 1.0) / rows * S, (S, S))
        d = np.minimum(dx, dy)
        hw = 0.35 * max(px, 1.0)
        seam = np.clip(hw + 0.5 - d, 0.0, 1.0)
        bevel = np.exp(-d / (1.5 * max(px, 1.0)))
        kb = np.maximum(1, np.round(rows * rings * rng.uniform(0.8, 1.2, nb))).astype(np.int64)
    else:
        board = np.zeros((S, S), dtype=np.int64)
        nb = 1
        seam = bevel = np.zeros((S, S))
        kb = np.array([rings], dtype=np.int64)

    phase = rng.random(nb)
    tone = 1.0 + np.clip(rng.normal(0.0, tone_var, nb), -2.5 * tone_var, 2.5 * tone_var)
    tint = rng.normal(0.0, 0.06 * tone_var, (nb, 3)) * base[None, :]
    shift = (rng.random(nb) * S).astype(np.int64)
    n_warp = blob(rng, S, 1.0 if planks else 0.8, 3.0 if planks else 2.5)
    n_fib = blob(rng, S, 2.5, 36.0)
    n_mott = blob(rng, S, 3.0, 6.0)
    cols = (xi[None, :] + shift[board]) % S  # each board sees a different stretch of noise
    rows_i = np.broadcast_to(xi[:, None], (S, S))
    w = n_warp[rows_i, cols]
    fib = n_fib[rows_i, cols]
    t = kb[board] * y + phase[board] + warp * w + 0.06 * fib
    f = t - np.floor(t)
    late = smoothstep(0.45, 0.96, f) * (1.0 - smoothstep(0.96, 1.0, f))
    g = np.clip(contrast * (0.75 * late + 0.35 * (0.5 + 0.3 * fib)), 0.0, 1.0)
    board_col = base[None, :] * tone[:, None] + tint
    bc = board_col[board]
    img = bc + (acc[None, None, :] - bc) * g[..., None]
    img = img * (1.0 + 0.035 * n_mott)[..., None]
    img = img * (1.0 - 0.1 * bevel - 0.45 * seam)[..., None]
    return img


def render_fabric(q: Params, S: int, rng: np.random.Generator) -> np.ndarray:
    base, acc = q.color("base"), q.color("accent")
    pattern = q.choice("pattern", ("plain", "stripes", "check"))
    weave = q.choice("weave", ("plain", "twill"))
    n = q.int("threads", 8, 128)
    if n % 4:
        raise q.error("threads", "must be a multiple of 4")
    stripes = q.int("stripes", 1, 16)
    sw = q.float("stripe_width", 0.05, 0.9)
    mottle = q.float("mottle", 0.0, 0.3)
    x, y = uv_grid(S)
    u, v = x * n, y * n
    i = np.floor(u).astype(np.int64) % n  # warp thread index (1, S)
    j = np.floor(v).astype(np.int64) % n  # weft thread index (S, 1)
    fu, fv = u - np.floor(u), v - np.floor(v)
    over = ((i + j) % 2 == 0) if weave == "plain" else ((i + j) % 4 < 2)
    # thread cross-section profiles (rounded yarns) and a dip where the yarn dives under
    prof_u = np.sqrt(np.sin(np.pi * fu))
    prof_v = np.sqrt(np.sin(np.pi * fv))
    warp_b = 0.78 + 0.22 * prof_u * (0.75 + 0.25 * prof_v)
    weft_b = 0.74 + 0.22 * prof_v * (0.75 + 0.25 * prof_u)
    bright = np.where(over, warp_b, weft_b)
    warp_tone = 1.0 + rng.normal(0.0, 0.035, n)
    weft_tone = 1.0 + rng.normal(0.0, 0.035, n)
    tone = np.where(over, warp_tone[i], weft_tone[j])

    def stripe(idx):
        return (((idx + 0.5) * stripes / n) % 1.0) < sw

    warp_is_acc = stripe(i) if pattern in ("stripes", "check") else np.zeros_like(i, dtype=bool)
    weft_is_acc = stripe(j) if pattern == "check" else np.zeros_like(j, dtype=bool)
    is_acc = np.where(over, warp_is_acc, weft_is_acc)
    col = np.where(is_acc[..., None], acc, base)
    mott = blob(rng, S, 3.0)
    fuzz = wrap_blur(rng.standard_normal((S, S)), 0.5)
    shade = bright * tone * (1.0 + 0.6 * mottle * mott + 0.03 * fuzz)
    img = col * shade[..., None]
    img = wrap_blur(img, 0.35 * S / 128.0)
    return img / 0.93  # keep the mean near the base colour


def render_tiles(q: Params, S: int, rng: np.random.Generator) -> np.ndarray:
    base, grout_c, alt = q.color("base"), q.color("accent"), q.color("alt")
    n = q.int("count", 2, 8)
    g = q.float("grout", 0.0, 0.2)
    var = q.float("variation", 0.0, 0.3)
    checker = q.bool("checker")
    if checker and n % 2:
        raise q.error("count", "must be even for a checkerboard to tile")
    x, y = uv_grid(S)
    i = np.floor(x * n).astype(np.int64) % n
    j = np.floor(y * n).astype(np.int64) % n
    dx = line_dist(x, n) * S
    dy = line_dist(y, n) * S
    d = np.minimum(dx, dy)  # px to the nearest grout line
    hw = max(0.5 * g * S / n, 0.45)
    grout = np.clip(hw + 0.5 - d, 0.0, 1.0)
    tone = 1.0 + rng.normal(0.0, var, (n, n))
    tint = rng.normal(0.0, 0.1 * var, (n, n, 3)) * base
    tile_col = np.where(((i + j) % 2 == 1)[..., None] & checker, alt, base)
    tile_col = tile_col * tone[j, i][..., None] + tint[j, i]
    glaze = blob(rng, S, 2.0 * n)
    # soft bevel: darker next to the grout, faint highlight on the upper-left of each tile
    fu = (x * n) % 1.0
    fv = (y * n) % 1.0
    edge = np.exp(-np.maximum(d - hw, 0.0) / max(1.2, 0.04 * S / n))
    light = 0.03 * (0.5 - 0.5 * (fu + fv))
    img = tile_col * (1.0 + 0.02 * glaze - 0.1 * edge + light)[..., None]
    gnoise = wrap_blur(rng.standard_normal((S, S)), 0.7)
    gcol = grout_c[None, None, :] * (1.0 + 0.05 * gnoise)[..., None]
    return img + (gcol - img) * grout[..., None]


def render_carpet(q: Params, S: int, rng: np.random.Generator) -> np.ndarray:
    base, acc = q.color("base"), q.color("accent")
    pattern = q.choice("pattern", ("plain", "border", "persian"))
    pile = q.float("pile", 0.0, 0.3)
    mottle = q.float("mottle", 0.0, 0.3)
    bw = q.float("border", 0.02, 0.3)
    x, y = uv_grid(S)
    aa = 0.7 / S
    mid = np.asarray(base) * 0.55 + np.asarray(acc) * 0.45
    dark = np.asarray(base) * 0.55
    img = np.broadcast_to(base, (S, S, 3)).astype(np.float64)

    def band(dist, lo, hi):
        return smoothstep(lo - aa, lo + aa, dist) * (1.0 - smoothstep(hi - aa, hi + aa, dist))

    if pattern != "plain":
        de = np.minimum(np.minimum(x, 1 - x), np.minimum(y, 1 - y))  # distance to the tile edge
        outer = 1.0 - smoothstep(bw - aa, bw + aa, de)  # whole border zone
        if pattern == "border":
            img = lerp(img, acc, outer)
            img = lerp(img, mid, band(de, bw * 0.35, bw * 0.5))
            img = lerp(img, acc, band(de, bw * 1.35, bw * 1.5))
        else:
            # border zone: accent band with a repeating lozenge chain and guard stripes
            img = lerp(img, dark, outer)
            along = np.where(np.minimum(x, 1 - x) < np.minimum(y, 1 - y), y, x)
            m = max(2, round(1.0 / (bw * 1.6)))
            cu = np.abs((along * m) % 1.0 - 0.5) * 2  # 0 at motif centre
            cv = np.abs(de / bw - 0.5) * 2
            loz = (cu + cv) < 0.75
            img = lerp(img, acc, outer * smoothstep(0.8, 0.7, cu + cv))
            img = lerp(img, base, outer * smoothstep(0.35, 0.25, cu + cv) * loz)
            img = lerp(img, acc, band(de, bw, bw * 1.12))
            img = lerp(img, mid, band(de, bw * 1.25, bw * 1.32))
            # field: diamond lattice of small motifs
            fld = smoothstep(bw * 1.32, bw * 1.32 + aa, de)
            k = 8
            a = (x + y) * k
            b = (x - y) * k
            la = np.abs(a - np.round(a))
            lb = np.abs(b - np.round(b))
            lattice = np.maximum(smoothstep(0.06, 0.02, la), smoothstep(0.06, 0.02, lb))
            img = lerp(img, mid, fld * lattice * 0.8)
            cx, cy = np.abs(x - 0.5), np.abs(y - 0.5)
            # central medallion: stepped diamond with a core
            r = cx + cy
            img = lerp(img, acc, fld * smoothstep(0.25 + aa, 0.25 - aa, r))
            img = lerp(img, dark, fld * smoothstep(0.20 + aa, 0.20 - aa, r))
            img = lerp(img, mid, fld * smoothstep(0.12 + aa, 0.12 - aa, r))
            img = lerp(img, acc, fld * smoothstep(0.05 + aa, 0.05 - aa, np.maximum(cx, cy)))
            # corner spandrels
            rc = (0.5 - cx) + (0.5 - cy)
            img = lerp(img, acc, fld * smoothstep(0.36 + aa, 0.36 - aa, rc))
            img = lerp(img, dark, fld * smoothstep(0.3 + aa, 0.3 - aa, rc))
    img = wrap_blur(img, 0.5 * S / 128.0)
    fine = wrap_blur(rng.standard_normal((S, S)), 0.55 * S / 128.0)
    fine /= fine.std() + 1e-9
    mott = blob(rng, S, 4.0)
    tuft = blob(rng, S, 20.0)
    shade = 1.0 + pile * fine + mottle * mott + 0.4 * pile * tuft
    return img * shade[..., None]


def render_wallpaper(q: Params, S: int, rng: np.random.Generator) -> np.ndarray:
    base, acc = q.color("base"), q.color("accent")
    style = q.choice("style", ("stripes", "damask", "diamonds", "dots"))
    n = q.int("repeats", 1, 16)
    contrast = q.float("contrast", 0.0, 1.0)
    x, y = uv_grid(S)
    aa = 0.8 / S  # antialiasing width in tile units
    if style == "stripes":
        f = (x * n) % 1.0
        wide = smoothstep(0.0, aa * n, f) * smoothstep(0.42 + aa * n, 0.42, f)
        pin = np.abs(f - 0.71) < 0.018 + 0.5 * aa * n
        m = np.broadcast_to(np.maximum(0.8 * wide, pin * 1.0), (S, S))
    else:
        # centred rectangular lattice (points at cell corners and centres): any n tiles
        u, v = x * n, y * n
        du1, dv1 = u - np.round(u), v - np.round(v)
        du2, dv2 = u - np.floor(u) - 0.5, v - np.floor(v) - 0.5
        first = (np.abs(du1) + np.abs(dv1)) < (np.abs(du2) + np.abs(dv2))
        du = np.where(first, du1, du2)
        dv = np.where(first, dv1, dv2)
        e = aa * n
        if style == "dots":
            r = np.sqrt(du * du + dv * dv)
            m = smoothstep(0.1 + e, 0.1 - e, r)
        elif style == "diamonds":
            a = (x + y) * n
            b = (x - y) * n
            la = np.abs(a - np.round(a))
            lb = np.abs(b - np.round(b))
            lines = np.maximum(smoothstep(0.03 + e, 0.03 - e, la), smoothstep(0.03 + e, 0.03 - e, lb))
            r = np.sqrt(du * du + dv * dv)
            dots = smoothstep(0.06 + e, 0.06 - e, r) * (~first)
            m = np.maximum(0.7 * lines, dots)
        else:  # damask-like flower motif: petals + core + a lozenge frame on the other lattice
            r = np.sqrt(du * du + (dv * 0.85) ** 2)
            th = np.arctan2(dv, du)
            petal_r = 0.2 * (0.55 + 0.45 * np.abs(np.cos(2 * th))) + 0.05 * np.cos(8 * th)
            petals = smoothstep(petal_r + e, petal_r - e, r) * first
            core = smoothstep(0.045 + e, 0.045 - e, r)
            ring = smoothstep(0.015 + e, 0.0, np.abs(r - 0.3)) * first
            lr = np.abs(du) + np.abs(dv)
            loz = smoothstep(0.12 + e, 0.12 - e, lr) * (~first) * (1 - smoothstep(0.06 + e, 0.06 - e, lr))
            m = np.clip(np.maximum.reduce([petals * (1 - core), ring * 0.6, loz * 0.8]), 0, 1)
    img = lerp(base, acc, contrast * m)
    paper = blob(rng, S, 5.0)
    fine = wrap_blur(rng.standard_normal((S, S)), 0.6)
    return img * (1.0 + 0.007 * paper + 0.008 * fine)[..., None]


def render_brick(q: Params, S: int, rng: np.random.Generator) -> np.ndarray:
    """Running-bond brick: ``courses`` rows of ``per_course`` bricks a tile, each row offset by half
    a brick, mortar joints ``mortar`` of a course high; per-brick tone; ``painted`` flattens the
    tone and the surface noise (a coat of paint over the bricks)."""
    base, mortar_c = q.color("base"), q.color("accent")
    rows = q.int("courses", 2, 32)
    per = q.int("per_course", 1, 8)
    m = q.float("mortar", 0.0, 0.3)
    var = q.float("variation", 0.0, 0.3)
    painted = q.bool("painted")
    x, y = uv_grid(S)
    row = np.floor(y * rows).astype(np.int64) % rows
    xs = (x * per + 0.5 * (row % 2)) % per  # half-brick offset on odd rows: still periodic over the tile
    col = np.floor(xs).astype(np.int64) % per
    dv = line_dist(y, rows) * S  # px to the nearest bed joint
    du = np.abs(((xs + 0.5) % 1.0) - 0.5) * S / per  # px to the nearest head joint
    hw = max(0.5 * m * S / rows, 0.45)
    joint = np.clip(hw + 0.5 - np.minimum(dv, du), 0.0, 1.0)
    k = 0.35 if painted else 1.0
    tone = 1.0 + rng.normal(0.0, var * k, (rows, per))
    tint = rng.normal(0.0, 0.15 * var * k, (rows, per, 3)) * base
    brick = base * tone[row, col][..., None] + tint[row, col]
    fine = wrap_blur(rng.standard_normal((S, S)), 0.7)
    fine /= fine.std() + 1e-9
    img = brick * (1.0 + (0.015 if painted else 0.05) * fine + 0.04 * k * blob(rng, S, 3.0 * rows))[..., None]
    gcol = mortar_c[None, None, :] * (1.0 + 0.04 * fine)[..., None]
    return img + (gcol - img) * joint[..., None]


def render_concrete(q: Params, S: int, rng: np.random.Generator) -> np.ndarray:
    base = q.color("base")
    blotch = q.float("blotch", 0.0, 0.3)
    pores = q.float("pores", 0.0, 1.0)
    big = fbm(rng, S, 1.6, 24)
    mid = blob(rng, S, 14.0)
    fine = wrap_blur(rng.standard_normal((S, S)), 0.6)
    fine /= fine.std() + 1e-9
    n_pores = int(pores * 0.004 * 128 * 128)  # per tile, independent of size
    pts = rng.random((n_pores, 2))
    rad = rng.uniform(0.4, 1.0, n_pores)
    n_spk = int(0.002 * 128 * 128)
    spk = rng.random((n_spk, 2))
    px = S / 128.0
    pm = np.zeros((S, S), dtype=np.float32)
    idx = (pts * S).astype(np.int64) % S
    np.add.at(pm, (idx[:, 1], idx[:, 0]), (rad * px * 2.0) ** 2)
    pm = wrap_blur(pm, 0.6 * px)
    sm = np.zeros((S, S), dtype=np.float32)
    sidx = (spk * S).astype(np.int64) % S
    np.add.at(sm, (sidx[:, 1], sidx[:, 0]), 1.0)
    sm = wrap_blur(sm, 0.5 * px)
    pm = np.clip(pm / (pm.max() + 1e-9) * 1.6, 0, 1) if n_pores else pm
    sm = np.clip(sm / (sm.max() + 1e-9), 0, 1) if n_spk else sm
    shade = 1.0 + blotch * big + 0.35 * blotch * mid + 0.035 * fine - 0.35 * pm + 0.06 * sm
    gray = np.full(3, float(np.mean(base)))
    # blotches drift slightly toward neutral grey so the tint is not perfectly flat
    drift = lerp(base, gray, 0.15 + 0.15 * np.clip(big * 0.5, -1, 1))
    return drift * shade[..., None]


def render_plaster(q: Params, S: int, rng: np.random.Generator) -> np.ndarray:
    base = q.color("base")
    blotch = q.float("blotch", 0.0, 0.3)
    trowel = q.float("trowel", 0.0, 0.2)
    big = fbm(rng, S, 2.0, 16)
    ang = rng.uniform(0, math.pi)
    s1 = oriented(rng, S, 1.5, 7.0, ang)
    s2 = oriented(rng, S, 1.5, 7.0, ang + rng.uniform(0.9, 2.2))
    strokes = np.abs(s1) * 0.6 + np.abs(s2) * 0.4
    strokes = strokes - strokes.mean()
    fine = wrap_blur(rng.standard_normal((S, S)), 0.7)
    fine /= fine.std() + 1e-9
    shade = 1.0 + blotch * big + trowel * strokes + 0.008 * fine
    return base * shade[..., None]


def render_marble(q: Params, S: int, rng: np.random.Generator) -> np.ndarray:
    base, acc = q.color("base"), q.color("accent")
    nv = q.int("veins", 1, 8)
    dirn = q.p["direction"]
    if (
        not isinstance(dirn, list | tuple)
        or len(dirn) != 2
        or not all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in dirn)
        or not any(dirn)
        or max(abs(int(v)) for v in dirn) > 4
    ):
        raise q.error("direction", "must be [kx, ky] with small ints (|k| <= 4), not both 0")
    kx, ky = int(dirn[0]), int(dirn[1])
    turb = q.float("turbulence", 0.0, 3.0)
    width = q.float("width", 0.001, 0.05)
    strength = q.float("strength", 0.0, 1.0)
    x, y = uv_grid(S)
    warp1 = fbm(rng, S, 2.0, 8)  # large, smooth meanders
    warp2 = fbm(rng, S, 1.3, 40)  # fine wiggle
    warp3 = fbm(rng, S, 2.2, 10)
    cloud = fbm(rng, S, 1.8, 20)
    thick = blob(rng, S, 2.0)
    w_px = max(width * S, 0.6)
    thick_m = np.clip(0.35 + 0.65 * (0.5 + 0.5 * thick), 0.15, 1.3)
    d1 = level_dist_px(turb * (0.5 * warp1 + 0.05 * warp2), nv * kx, nv * ky)
    vein = np.exp(-((d1 / (w_px * thick_m)) ** 2))
    # a soft stained halo around the main veins
    vein = np.maximum(vein, 0.3 * np.exp(-((d1 / (w_px * 6.0)) ** 2)) * (0.5 + 0.5 * thick))
    # secondary, thinner veins in the perpendicular integer direction
    d2 = level_dist_px(turb * (0.8 * warp3 + 0.08 * warp2), (nv + 1) * ky, -(nv + 1) * kx)
    vein2 = 0.45 * np.exp(-((d2 / max(0.5 * w_px, 0.7)) ** 2)) * np.clip(0.8 * thick, 0, 1)
    m = np.clip(strength * np.maximum(vein, vein2), 0, 1)
    img = lerp(base, acc, m)
    lum_dir = 1.0 if lum(base) > lum(acc) else -1.0
    return img * (1.0 + 0.04 * lum_dir * cloud)[..., None]


def render_metal(q: Params, S: int, rng: np.random.Generator) -> np.ndarray:
    base = q.color("base")
    streak = q.float("streak", 0.0, 0.3)
    direction = q.choice("direction", ("horizontal", "vertical"))
    sheen = q.float("sheen", 0.0, 0.3)
    fine = spectral_noise(
        rng,
        S,
        3,
        96,
        lambda kx, ky: (
            np.exp(-0.5 * (kx / 1.2) ** 2) * (np.abs(ky) >= 8) * np.maximum(np.abs(ky), 1.0) ** -0.3
        ),
    )
    coarse = blob(rng, S, 1.0, 14.0)
    broad = blob(rng, S, 1.0, 2.0)
    scratch = spectral_noise(rng, S, 2, 60, lambda kx, ky: np.exp(-0.5 * (kx / 0.8) ** 2) * (np.abs(ky) > 20))
    scratch = np.clip(scratch - 2.2, 0, None)
    shade = 1.0 + streak * (0.7 * fine + 0.5 * coarse) + sheen * broad + 0.5 * streak * scratch
    if direction == "vertical":
        shade = shade.T
    return base * shade[..., None]

