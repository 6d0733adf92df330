"""The non-repeating kinds (book rows, paintings, the sky outside the windows): each kind's
recipe sampler and renderer (see :mod:`autophoto.world.textures`)."""

from __future__ import annotations

import math

import cv2
import numpy as np

from ._core import (
    ART_PALETTES,
    BOOK_COLORS,
    LANDSCAPE_PALETTES,
    MONDRIAN,
    PAINTING_STYLES,
    Params,
    blob,
    jittered,
    lerp,
    lum,
    mix,
    oriented,
    pick_one,
    shaded,
    smoothstep,
    spectral_noise,
    uv_grid,
)


def sample_books(rng, base, acc, cols):
    if cols is None:
        if base is not None:
            b = np.asarray(base)
            cols = [jittered(rng, b * f, 0.04) for f in (0.6, 0.8, 1.0, 1.15)]
            if acc is not None:
                cols.append(list(acc))
        else:
            idx = rng.choice(len(BOOK_COLORS), size=int(rng.integers(5, 9)), replace=False)
            cols = [jittered(rng, BOOK_COLORS[i], 0.03) for i in idx]
    if len(cols) == 1:
        cols = [cols[0], shaded(cols[0], 0.75)]
    back = base if base is not None else jittered(rng, (0.10, 0.08, 0.07), 0.1)
    return {
        "colors": cols,
        "back": back,
        "count": int(rng.integers(9, 18)),
        "height_var": float(rng.uniform(0.12, 0.3)),
        "titles": float(rng.uniform(0.35, 0.8)),
    }


def sample_painting(rng, base, acc, cols):
    style = str(pick_one(rng, PAINTING_STYLES))
    p: dict = {"style": style}
    if style == "landscape":
        pal = [list(c) for c in pick_one(rng, LANDSCAPE_PALETTES)]
        pal = [jittered(rng, c, 0.03) for c in pal]
        p["layers"] = int(rng.integers(3, 6))
        p["sun"] = bool(rng.random() < 0.6)
        p["water"] = bool(rng.random() < 0.35)
    elif style == "geometric":
        p["variant"] = str(pick_one(rng, ("grid", "shapes")))
        if p["variant"] == "grid" and rng.random() < 0.6:
            pal = [list(c) for c in MONDRIAN]
        else:
            pal = [jittered(rng, c, 0.02) for c in pick_one(rng, ART_PALETTES)]
    else:
        pal = [jittered(rng, c, 0.03) for c in pick_one(rng, ART_PALETTES)]
        if style == "colorfield":
            p["fields"] = int(rng.integers(2, 4))
        else:
            p["angle"] = float(rng.uniform(0, 180))
            p["strokes"] = float(rng.uniform(0.03, 0.06))
    order = rng.permutation(len(pal)).tolist()
    if style != "landscape":  # landscape colours have fixed roles
        pal = [pal[i] for i in order]
    if cols is not None:
        pal = list(cols)
        if acc is not None:
            pal.append(acc)
        while len(pal) < 3:
            pal.append(shaded(pal[-1], 0.6) if lum(pal[-1]) > 0.5 else mix(pal[-1], (1, 1, 1), 0.5))
    elif base is not None or acc is not None:
        given = [c for c in (base, acc) if c is not None]
        pal = given + pal[: max(3, 5 - len(given))]
    if base is not None:
        bg = base
    elif style == "geometric" and p.get("variant") == "grid":
        bg = [0.93, 0.92, 0.88]
    elif style == "geometric":
        bg = pick_one(rng, ([0.93, 0.90, 0.83], [0.90, 0.88, 0.84], [0.15, 0.16, 0.18], pal[-1]))
    elif style == "colorfield":
        bg = shaded(pal[-1], 0.7)
    else:
        bg = [0.93, 0.91, 0.86]
    p["colors"] = pal
    p["background"] = bg
    return p


def sample_sky(rng, base, acc, cols):
    zen = base if base is not None else jittered(rng, (0.42, 0.63, 0.90), 0.04)
    hor = acc if acc is not None else jittered(rng, (0.84, 0.90, 0.97), 0.015)
    skyline = str(pick_one(rng, ("none", "city", "trees", "hills")))
    return {
        "zenith": zen,
        "horizon": hor,
        "clouds": float(rng.uniform(0.15, 0.6)),
        "skyline": skyline,
        "skyline_height": float(rng.uniform(0.08, 0.22)) if skyline != "none" else 0.0,
    }


def render_books(q: Params, S: int, rng: np.random.Generator) -> np.ndarray:
    cols = q.colors("colors", 2)
    back = q.color("back")
    n = q.int("count", 3, 64)
    hv = q.float("height_var", 0.0, 0.6)
    titles = q.float("titles", 0.0, 1.0)
    wts = rng.uniform(0.55, 1.6, n)
    edges = np.round(np.concatenate([[0.0], np.cumsum(wts) / wts.sum()]) * S).astype(np.int64)
    edges[-1] = S
    xs = np.arange(S)
    book = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, n - 1)  # (S,)
    left, right = edges[book], edges[book + 1]
    width = np.maximum(right - left, 1)
    u = (xs + 0.5 - left) / width  # 0..1 across each spine
    ci = rng.integers(0, len(cols), n)
    # avoid the same colour on neighbours where possible
    for k in range(1, n):
        if ci[k] == ci[k - 1] and len(cols) > 1:
            ci[k] = (ci[k] + 1 + rng.integers(0, len(cols) - 1)) % len(cols)
    if n > 1 and ci[-1] == ci[0] and len(cols) > 2:
        ci[-1] = next(c for c in range(len(cols)) if c not in (ci[0], ci[-2]))
    bcol = cols[ci] * (1.0 + rng.normal(0.0, 0.07, (n, 1)))
    top = 0.03 + hv * rng.random(n)  # distance of the book top from the image top
    has_title = rng.random(n) < titles
    t_pos = rng.uniform(0.12, 0.3, n)
    t_h = rng.uniform(0.04, 0.09, n)
    t_two = rng.random(n) < 0.5
    label = rng.random(n) < 0.2
    t_col = np.where(rng.random(n)[:, None] < 0.6, np.array([0.85, 0.72, 0.42]), np.array([0.9, 0.88, 0.82]))
    x, y = uv_grid(S)
    b = book[None, :]
    spine_top = top[b]
    h = 1.0 - spine_top
    rel = (y - spine_top) / h  # 0 at the top of each book, 1 at the shelf
    inside = y >= spine_top
    img = np.broadcast_to(bcol[b], (S, S, 3)).astype(np.float64)
    # title bands: light bands near the top of the spine (optionally a second one lower down)
    aa = 1.0 / S
    band1 = smoothstep(t_pos[b] - aa, t_pos[b], rel) * smoothstep(t_pos[b] + t_h[b] + aa, t_pos[b] + t_h[b], rel)
    p2 = 1.0 - t_pos[b] * 0.6
    band2 = smoothstep(p2 - aa, p2, rel) * smoothstep(p2 + 0.6 * t_h[b] + aa, p2 + 0.6 * t_h[b], rel)
    lab_y = 0.45
    lab = (np.abs(rel - lab_y) < 0.12) & (np.abs(u[None, :] - 0.5) < 0.3)
    tm = (band1 + band2 * t_two[b]) * has_title[b] + lab * label[b] * 0.9
    tcol = np.where(label[b][..., None] & lab[..., None], np.array([0.88, 0.84, 0.74]), t_col[b])
    img = img + (tcol - img) * (np.clip(tm, 0, 1) * 0.85)[..., None]
    # rounded spine shading, dark gaps between books, faint cloth/leather grain
    roll = 0.7 + 0.3 * np.sqrt(np.clip(np.sin(np.pi * u), 0, 1))
    gap = np.clip(1.2 - np.minimum(u * width, (1.0 - u) * width) * 1.2 * (128.0 / S), 0, 1) * 0.5
    grain = spectral_noise(rng, S, 4, 40, lambda kx, ky: np.exp(-0.5 * (ky / 2.0) ** 2) * (np.abs(kx) > 3))
    shade = (roll * (1.0 - gap))[None, :] * (1.0 + 0.03 * grain)
    shade = shade * (1.0 - 0.25 * smoothstep(0.85, 1.0, y))  # shelf shadow at the bottom
    img = img * shade[..., None]
    # the shelf back above shorter books, with a soft shadow under the shelf above
    bk = back * (0.75 + 0.25 * smoothstep(0.0, 0.3, y))
    top_edge = smoothstep(spine_top - aa, spine_top + aa, y)
    out = bk[..., None, :] * np.ones((1, S, 1)) + (img - bk[..., None, :]) * (top_edge * inside)[..., None]
    return out


def render_painting(q: Params, S: int, rng: np.random.Generator) -> np.ndarray:
    style = q.choice("style", PAINTING_STYLES)
    cols = q.colors("colors", 3)
    bg = q.color("background")
    x, y = uv_grid(S)
    X = np.broadcast_to(x, (S, S))
    Y = np.broadcast_to(y, (S, S))
    aa = 0.8 / S
    if style == "colorfield":
        nf = q.int("fields", 2, 4)
        brush = oriented(rng, S, 2.0, 10.0, 0.0)
        brush2 = oriented(rng, S, 3.0, 12.0, math.pi / 2 + rng.normal(0, 0.2))
        img = bg * (1.0 + 0.025 * brush + 0.012 * brush2)[..., None]
        mx = rng.uniform(0.08, 0.12)
        my = rng.uniform(0.06, 0.09)
        gapf = rng.uniform(0.04, 0.07)
        hs = rng.uniform(0.6, 1.6, nf)
        hs = hs / hs.sum() * (1.0 - 2 * my - gapf * (nf - 1))
        edge_n = blob(rng, S, 10.0)
        fi = rng.permutation(len(cols))
        y0 = my
        for k in range(nf):
            c = cols[fi[k % len(cols)]]
            if np.abs(c - bg).sum() < 0.15:
                c = np.clip(c * 1.3 + 0.05, 0, 1)
            cy = y0 + hs[k] / 2
            d = np.maximum(np.abs(X - 0.5) - (0.5 - mx), np.abs(Y - cy) - hs[k] / 2)
            d = d + 0.006 * edge_n
            m = 1.0 - smoothstep(-0.045, 0.015, d)
            glow = 1.0 + 0.05 * (1.0 - smoothstep(0.0, 0.5, np.abs(Y - cy) / hs[k]))
            fc = c * (glow * (1.0 + 0.025 * brush + 0.015 * brush2))[..., None]
            img = img + (fc - img) * (m * 0.94)[..., None]
            y0 += hs[k] + gapf
    elif style == "geometric":
        variant = q.choice("variant", ("grid", "shapes"))
        img = np.broadcast_to(bg, (S, S, 3)).astype(np.float64)
        if variant == "grid":
            rects = [(0.0, 0.0, 1.0, 1.0)]
            lines = []
            for _ in range(int(rng.integers(5, 9))):
                areas = np.array([(r[2] - r[0]) * (r[3] - r[1]) for r in rects])
                k = int(rng.choice(len(rects), p=areas / areas.sum()))
                x0, y0, x1, y1 = rects.pop(k)
                vert = (x1 - x0) > (y1 - y0) if rng.random() < 0.7 else rng.random() < 0.5
                t = rng.uniform(0.3, 0.7)
                if vert:
                    s = x0 + (x1 - x0) * t
                    rects += [(x0, y0, s, y1), (s, y0, x1, y1)]
                    lines.append((s, y0, s, y1))
                else:
                    s = y0 + (y1 - y0) * t
                    rects += [(x0, y0, x1, s), (x0, s, x1, y1)]
                    lines.append((x0, s, x1, s))
            fills = [c for c in cols if lum(c) > 0.15 and np.abs(c - bg).sum() > 0.2]
            if not fills:
                fills = list(cols)
            order = rng.permutation(len(rects))
            nfill = min(len(rects), int(rng.integers(2, 5)))
            ink = min(cols, key=lum)
            if lum(ink) > 0.25:
                ink = np.array([0.08, 0.08, 0.09])
            for idx_f, k in enumerate(order[:nfill]):
                x0, y0, x1, y1 = rects[k]
                m = (X >= x0) & (X < x1) & (Y >= y0) & (Y < y1)
                img = np.where(m[..., None], fills[idx_f % len(fills)], img)
            lw = 0.012 + 0.008 * rng.random()
            for x0, y0, x1, y1 in lines:
                m = (X >= x0 - lw) & (X <= x1 + lw) & (Y >= y0 - lw) & (Y <= y1 + lw)
                img = np.where(m[..., None], ink, img)
        else:
            shapes = int(rng.integers(4, 8))
            last = -1
            for _ in range(shapes):
                ci = int(rng.integers(len(cols)))
                if ci == last or np.abs(cols[ci] - bg).sum() < 0.2:
                    ci = (ci + 1) % len(cols)
                last = ci
                c = cols[ci]
                kind = rng.choice(["circle", "half", "tri", "bar", "ring"], p=[0.3, 0.2, 0.2, 0.2, 0.1])
                cx, cy = rng.uniform(0.2, 0.8, 2)
                r = rng.uniform(0.1, 0.3)
                if kind in ("circle", "ring", "half"):
                    d = np.sqrt((X - cx) ** 2 + (Y - cy) ** 2) - r
                    if kind == "ring":
                        d = np.abs(d + r * 0.25) - r * 0.18
                    if kind == "half":
                        a = rng.uniform(0, 2 * math.pi)
                        d = np.maximum(d, (X - cx) * math.cos(a) + (Y - cy) * math.sin(a))
                elif kind == "tri":
                    a0 = rng.uniform(0, 2 * math.pi)
                    d = np.full((S, S), -np.inf)
                    for e in range(3):
                        a = a0 + e * 2 * math.pi / 3
                        d = np.maximum(d, (X - cx) * math.cos(a) + (Y - cy) * math.sin(a) - r * 0.55)
                else:
                    a = rng.choice([0.0, math.pi / 2, math.pi / 4, -math.pi / 4])
                    ca, sa = math.cos(a), math.sin(a)
                    lx = (X - cx) * ca + (Y - cy) * sa
                    ly = -(X - cx) * sa + (Y - cy) * ca
                    d = np.maximum(np.abs(lx) - r * 1.2, np.abs(ly) - r * 0.18)
                m = np.clip(0.5 - d / aa, 0, 1)
                img = img + (c - img) * m[..., None]
    elif style == "landscape":
        nl = q.int("layers", 2, 6)
        sun = q.bool("sun")
        water = q.bool("water")
        sky_top, sky_hor = cols[0], cols[1]
        far = cols[2]
        near = cols[3] if len(cols) > 3 else cols[2] * 0.5
        sun_c = cols[4] if len(cols) > 4 else np.array([1.0, 0.97, 0.88])
        horizon = rng.uniform(0.5, 0.62)
        wy = rng.uniform(0.74, 0.84) if water else 2.0
        img = lerp(sky_top, sky_hor, np.clip(Y / horizon, 0, 1) ** 1.3)
        sx, sy = rng.uniform(0.2, 0.8), rng.uniform(0.15, horizon - 0.12)
        if sun:
            r = np.sqrt((X - sx) ** 2 + (Y - sy) ** 2)
            img = img + (sun_c - img) * (0.5 * np.exp(-r / 0.12))[..., None]
            img = img + (sun_c - img) * np.clip((0.055 - r) / aa + 0.5, 0, 1)[..., None]
        clouds = oriented(rng, S, 1.5, 6.0, 0.0)
        cl = smoothstep(0.9, 2.2, clouds) * (Y < horizon)
        img = img + (np.array([1.0, 0.99, 0.97]) - img) * (0.5 * cl)[..., None]
        xs = x[0]
        lowest = min(wy, 1.0) - 0.04
        for k in range(nl):
            dk = k / max(nl - 1, 1)  # 0 = farthest
            kk = np.arange(1, 14)
            amps = kk ** -(1.4 + 0.5 * dk) * rng.normal(0, 1, kk.size)
            ph = rng.uniform(0, 2 * math.pi, kk.size)
            prof = (amps[:, None] * np.sin(2 * math.pi * kk[:, None] * xs[None, :] + ph[:, None])).sum(0)
            prof /= np.abs(prof).max() + 1e-9
            base_y = horizon - 0.12 * (1 - dk) + (lowest - horizon) * dk * 0.8
            amp = 0.12 * (1 - dk) + 0.05
            ridge = base_y - amp * prof
            c = mix(mix(far, sky_hor, 0.35 * (1 - dk)), near, dk)
            c = np.asarray(c)
            m = np.clip((Y - ridge[None, :]) * S + 0.5, 0, 1)
            depth = np.clip((Y - ridge[None, :]) / 0.25, 0, 1)
            lc = c * (1.0 - 0.12 * depth)[..., None]
            img = img + (lc - img) * m[..., None]
        if water:
            refl = lerp(sky_hor, sky_top, np.clip((Y - wy) / (1 - wy), 0, 1) ** 0.8) * 0.92
            rip = oriented(rng, S, 1.0, 30.0, 0.0)
            refl = refl * (1.0 + 0.06 * rip)[..., None]
            if sun:
                glint = np.exp(-np.abs(X - sx) / 0.05) * smoothstep(0.6, 1.8, rip)
                refl = refl + (sun_c - refl) * (0.6 * glint * (Y > wy))[..., None]
            m = np.clip((Y - wy) * S + 0.5, 0, 1)
            img = img + (refl - img) * m[..., None]
        brush = oriented(rng, S, 2.0, 16.0, 0.15)
        img = img * (1.0 + 0.015 * brush)[..., None]
        img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.6 * S / 128.0).astype(np.float64)
    else:  # gradient
        ang = math.radians(q.float("angle", -360.0, 360.0))
        strokes = q.float("strokes", 0.0, 0.3)
        warp = blob(rng, S, 1.5)
        t = (X - 0.5) * math.cos(ang) + (Y - 0.5) * math.sin(ang)
        t = np.clip((t / (abs(math.cos(ang)) * 0.5 + abs(math.sin(ang)) * 0.5 + 1e-9) + 1) / 2, 0, 1)
        t = np.clip(t + 0.08 * warp, 0, 1)
        nc = min(len(cols), 3 + int(rng.integers(0, 2)))
        pick = [cols[i] for i in rng.permutation(len(cols))[:nc]]
        pos = t * (nc - 1)
        i0 = np.clip(np.floor(pos).astype(np.int64), 0, nc - 2)
        fr = smoothstep(0.0, 1.0, pos - i0)
        stack = np.stack(pick)
        img = stack[i0] + (stack[i0 + 1] - stack[i0]) * fr[..., None]
        s_ang = ang + math.pi / 2 + rng.normal(0, 0.3)
        st1 = oriented(rng, S, 1.2, 8.0, s_ang)
        st2 = oriented(rng, S, 2.5, 22.0, s_ang + rng.normal(0, 0.4))
        img = img * (1.0 + strokes * (0.6 * st1 + 0.35 * st2))[..., None]
        dab = smoothstep(1.6, 2.8, st1)
        img = img + (np.asarray(pick[-1]) - img) * (0.2 * dab)[..., None]
    canvas = (np.sin(2 * math.pi * x * 64) * np.sin(2 * math.pi * y * 64)) * 0.012
    grain = rng.standard_normal((S, S)) * 0.01
    return img * (1.0 + canvas + grain)[..., None]


def render_sky(q: Params, S: int, rng: np.random.Generator) -> np.ndarray:
    zen, hor = q.color("zenith"), q.color("horizon")
    cover = q.float("clouds", 0.0, 1.0)
    skyline = q.choice("skyline", ("none", "city", "trees", "hills"))
    sh = q.float("skyline_height", 0.0, 0.4)
    x, y = uv_grid(S)
    X = np.broadcast_to(x, (S, S))
    Y = np.broadcast_to(y, (S, S))
    img = lerp(zen, hor, np.broadcast_to(np.clip(y, 0, 1) ** 0.9, (S, S)))
    # sun glow from an off-screen sun above
    gx = rng.uniform(-0.2, 1.2)
    r = np.sqrt((X - gx) ** 2 + (Y + 0.3) ** 2)
    img = img + (1.0 - img) * (0.25 * np.exp(-r / 0.45))[..., None]
    n1 = spectral_noise(
        rng,
        S,
        12,
        12,
        lambda kx, ky: (((2.2 * kx) ** 2 + ky * ky + 1.0) ** -0.95) * (kx * kx + ky * ky <= 144),
    )
    thr = 1.6 - 2.2 * cover
    c = smoothstep(thr, thr + 1.1, n1)
    c = c * (1.0 - 0.5 * smoothstep(0.55, 1.0, Y))
    under = np.clip(np.roll(n1, -max(1, S // 40), axis=0) - n1, 0, None)
    cloud_col = np.array([1.0, 1.0, 1.0]) * (1.0 - 0.12 * np.clip(under * 2.0, 0, 1))[..., None]
    cloud_col = cloud_col * np.array([0.99, 0.99, 1.0])
    img = img + (cloud_col - img) * (0.92 * c)[..., None]
    if skyline != "none" and sh > 0:
        xs = x[0]
        if skyline == "city":
            nb = int(rng.integers(14, 28))
            w = rng.uniform(0.5, 1.5, nb)
            edges = np.concatenate([[0], np.cumsum(w) / w.sum()])
            hts = sh * rng.uniform(0.35, 1.0, nb)
            bi = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, nb - 1)
            prof = hts[bi]
            col = np.asarray(mix(hor, (0.48, 0.53, 0.6), 0.45))
        elif skyline == "trees":
            kk = np.arange(1, 40)
            amps = kk**-0.9 * rng.normal(0, 1, kk.size)
            ph = rng.uniform(0, 2 * math.pi, kk.size)
            prof = (amps[:, None] * np.sin(2 * math.pi * kk[:, None] * xs[None, :] + ph[:, None])).sum(0)
            prof = sh * (0.7 + 0.3 * prof / (np.abs(prof).max() + 1e-9))
            col = np.asarray(mix(hor, (0.32, 0.45, 0.36), 0.5))
        else:
            kk = np.arange(1, 6)
            amps = kk**-1.5 * rng.normal(0, 1, kk.size)
            ph = rng.uniform(0, 2 * math.pi, kk.size)
            prof = (amps[:, None] * np.sin(2 * math.pi * kk[:, None] * xs[None, :] + ph[:, None])).sum(0)
            prof = sh * (0.65 + 0.35 * prof / (np.abs(prof).max() + 1e-9))
            col = np.asarray(mix(hor, (0.45, 0.58, 0.52), 0.4))
        ridge = 1.0 - prof
        m = np.clip((Y - ridge[None, :]) * S + 0.5, 0, 1)
        haze = 1.0 - 0.08 * smoothstep(0.0, 1.0, (Y - ridge[None, :]) / np.maximum(prof[None, :], 1e-3))
        img = img + (col * haze[..., None] - img) * m[..., None]
    return img

