"""Procedural textures for the generated homes.

Every texture is described by a small JSON-serialisable *recipe* (``params``) that
:func:`sample_texture_params` draws from a :class:`numpy.random.Generator`, and is rendered
by :func:`make_texture` into an ``(size, size, 3)`` ``uint8`` RGB image.  Rendering is
deterministic: all randomness inside :func:`make_texture` comes from
``numpy.random.default_rng(params["seed"])``, so a recipe stored in a scene description
reproduces the same pixels on any machine (given the same numpy version).

Texture kinds
-------------
Repeating kinds (see :data:`TILING_KINDS`) tile seamlessly in both directions: all their
noise is periodic over the tile (spectral synthesis with integer frequencies, wrapped
blurs, integer pattern repeats), so they can be repeated on floors and walls.

``wood``
    Floorboards: ``rows`` rows of planks running along x (horizontal in the image), each
    row cut by ``joints`` staggered end joints; every board has its own tone and grain
    phase, boards are separated by thin dark seams.  With ``planks=False`` it is plain,
    continuous grain for furniture surfaces.  Params: ``base`` (earlywood colour),
    ``accent`` (latewood / grain line colour), ``planks`` (bool), ``rows`` (plank rows per
    tile, 1..16), ``joints`` (end joints per row, 1..4), ``rings`` (grain lines per board
    with planks, per tile without, 1..64), ``warp`` (grain waviness in ring periods,
    0..10), ``contrast`` (0..1, strength of grain lines), ``tone_var`` (0..0.5, per-board
    brightness spread).
``fabric``
    Woven cloth: a fine plain or twill weave of ``threads`` threads per tile with per-thread
    tone jitter and low-frequency mottling; optional yarn-dyed stripes or checks.  Params:
    ``base``, ``accent`` (stripe colour), ``pattern`` ("plain" | "stripes" | "check"),
    ``weave`` ("plain" | "twill"), ``threads`` (multiple of 4, 8..128), ``stripes``
    (stripe repeats per tile, 1..16), ``stripe_width`` (fraction of a repeat, 0.05..0.9),
    ``mottle`` (0..0.3).
``tiles``
    Square ceramic tiles with grout lines, per-tile tone variation, a slight bevel and
    glaze mottling.  Params: ``base`` (tile colour), ``accent`` (grout colour), ``alt``
    (second tile colour for checkerboards), ``count`` (tiles per side, 2..8; even when
    ``checker``), ``grout`` (grout width as a fraction of the tile pitch, 0..0.2),
    ``variation`` (0..0.3, per-tile tone spread), ``checker`` (bool).
``carpet``
    Cut-pile carpet / rug: fine pile noise and mottling; ``pattern`` "plain" (wall-to-wall),
    "border" (a rug with a framed field) or "persian" (persian-ish geometric rug: borders,
    central medallion, corner spandrels and a small diamond lattice).  Params: ``base``
    (field colour), ``accent`` (border / motif colour), ``pattern``, ``pile`` (0..0.3, pile
    noise), ``mottle`` (0..0.3), ``border`` (border width as a fraction of the tile,
    0.02..0.3).  The border patterns are mirror-symmetric, so they too tile seamlessly
    (a rug geom normally shows one repeat).
``wallpaper``
    Low-contrast wallpaper: ``style`` "stripes" (regency stripes with pinstripes),
    "damask" (stylised flower motif on a centred lattice), "diamonds" (harlequin lattice of
    thin lines with dots) or "dots" (small polka dots).  Params: ``base``, ``accent``
    (motif colour), ``style``, ``repeats`` (motif repeats per tile, 1..16), ``contrast``
    (0..1, how far the motif moves from base to accent).
``concrete``
    Grey, low-contrast blotchy multi-scale noise with fine grain, tiny dark pores and a few
    light aggregate specks.  Params: ``base``, ``blotch`` (0..0.3), ``pores`` (0..1,
    pore density).
``plaster``
    Smooth painted plaster: very soft blotches plus faint diagonal trowel strokes.
    Params: ``base``, ``blotch`` (0..0.3), ``trowel`` (0..0.2).
``marble``
    Polished stone: cloudy base with turbulent primary veins along an integer direction
    and finer secondary veins.  Params: ``base``, ``accent`` (vein colour), ``veins``
    (primary vein repeats per tile, 1..8), ``direction`` ([kx, ky] small ints, vein
    orientation), ``turbulence`` (0..3), ``width`` (vein half-width as a fraction of the tile,
    0.001..0.05), ``strength``
    (0..1, vein opacity).
``metal``
    Brushed metal: fine directional streaks at two scales plus a broad sheen.  Params:
    ``base``, ``streak`` (0..0.3, streak strength), ``direction`` ("horizontal" |
    "vertical", brushing direction), ``sheen`` (0..0.3).

``brick``
    Running-bond brickwork (world 2's apartments): ``courses`` rows of ``per_course`` bricks per
    tile, odd rows offset by half a brick, mortar joints, per-brick tone; ``painted`` flattens
    tone and grain (a coat of paint).  Params: ``base`` (brick colour), ``accent`` (mortar),
    ``courses`` (2..32), ``per_course`` (1..8), ``mortar`` (joint height as a fraction of a
    course, 0..0.3), ``variation`` (0..0.3, per-brick tone spread), ``painted`` (bool).

Non-repeating kinds:

``painting``
    Framed wall art (the frame is geometry, not part of the texture).  ``style`` chooses:
    "colorfield" (Rothko-like soft stacked rectangles on a ground; extra param ``fields``
    2..4), "geometric" (``variant`` "grid" = Mondrian-like black grid with primary fills,
    "shapes" = Bauhaus circles, half-discs, triangles and bars), "landscape" (sky gradient,
    optional sun, ``layers`` 2..6 of hills / mountains with atmospheric perspective,
    optional ``water`` with reflections; extra params ``layers``, ``sun``, ``water``) and
    "gradient" (soft multi-colour gradient with visible brush strokes; extra params
    ``angle`` in degrees and ``strokes`` 0..0.3).  Common params: ``style``, ``colors``
    (list of >= 3 RGB colours; for landscapes: sky top, sky at horizon, far hills, near
    hills, sun), ``background`` (ground / canvas colour).  A fine canvas weave is added.
``sky``
    The view out of a window: bright daylight gradient from ``zenith`` (top) to ``horizon``
    (bottom), soft clouds, optionally a hazy distant ``skyline`` ("none" | "city" |
    "trees" | "hills") of height ``skyline_height`` (fraction of the image, 0..0.4).
    ``clouds`` (0..1) is the cloud cover.  Default recipes have mean luminance > 170.
``books``
    A row of book spines for bookshelf rows: vertical bands of varied widths, colours
    and heights (dark shelf back above shorter books), rounded-spine shading and a few
    lighter title bands.  Widths always sum to the tile width, so it tiles horizontally.
    Params: ``colors`` (list of >= 2 spine colours), ``back`` (colour behind/above the
    books), ``count`` (books per tile, 3..64), ``height_var`` (0..0.6, how much shorter
    books may be), ``titles`` (0..1, fraction of books with title bands).

Palettes
--------
``sample_texture_params(kind, rng, palette)`` accepts an optional palette dict of RGB floats
in [0, 1]: ``"base"`` (main colour; for sky the zenith, for books the shelf back, for
paintings the background), ``"accent"`` (secondary colour; for sky the horizon) and
``"colors"`` (list of RGB; paintings and books).  Missing entries get tasteful per-kind
defaults (oak / walnut / birch woods, muted fabrics, white / grey / terracotta tiles, ...).
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from . import art, materials
from ._core import (
    MAX_SIZE,
    MIN_SIZE,
    PAINTING_STYLES,
    TEXTURE_KINDS,
    Params,
    canon,
    kinds_hint,
    read_palette,
    to_uint8,
)

__all__ = ["TEXTURE_KINDS", "TILING_KINDS", "PAINTING_STYLES", "KINDS", "Kind", "make_texture", "sample_texture_params"]


@dataclass(frozen=True)
class Kind:
    """One texture kind: how its recipe is drawn, how it is rendered, what a recipe must hold."""

    sample: Callable  # (rng, base, accent, colors) -> params
    render: Callable  # (Params, size, rng) -> float RGB image in [0, 1]
    tiles: bool  # tiles seamlessly in both directions
    required: tuple[str, ...]  # the params a recipe must hold (besides "seed")


#: The one table of texture kinds, in :data:`TEXTURE_KINDS` order.
KINDS: dict[str, Kind] = {
    "wood": Kind(materials.sample_wood, materials.render_wood, tiles=True,
        required=("base", "accent", "planks", "rows", "joints", "rings", "warp", "contrast", "tone_var")),
    "fabric": Kind(materials.sample_fabric, materials.render_fabric, tiles=True,
        required=("base", "accent", "pattern", "weave", "threads", "stripes", "stripe_width", "mottle")),
    "tiles": Kind(materials.sample_tiles, materials.render_tiles, tiles=True,
        required=("base", "accent", "alt", "count", "grout", "variation", "checker")),
    "carpet": Kind(materials.sample_carpet, materials.render_carpet, tiles=True,
        required=("base", "accent", "pattern", "pile", "mottle", "border")),
    "wallpaper": Kind(materials.sample_wallpaper, materials.render_wallpaper, tiles=True,
        required=("base", "accent", "style", "repeats", "contrast")),
    "concrete": Kind(materials.sample_concrete, materials.render_concrete, tiles=True,
        required=("base", "blotch", "pores")),
    "plaster": Kind(materials.sample_plaster, materials.render_plaster, tiles=True,
        required=("base", "blotch", "trowel")),
    "marble": Kind(materials.sample_marble, materials.render_marble, tiles=True,
        required=("base", "accent", "veins", "direction", "turbulence", "width", "strength")),
    "metal": Kind(materials.sample_metal, materials.render_metal, tiles=True,
        required=("base", "streak", "direction", "sheen")),
    "brick": Kind(materials.sample_brick, materials.render_brick, tiles=True,
        required=("base", "accent", "courses", "per_course", "mortar", "variation", "painted")),
    "painting": Kind(art.sample_painting, art.render_painting, tiles=False,
        required=("style", "colors", "background")),
    "sky": Kind(art.sample_sky, art.render_sky, tiles=False,
        required=("zenith", "horizon", "clouds", "skyline", "skyline_height")),
    "books": Kind(art.sample_books, art.render_books, tiles=False,
        required=("colors", "back", "count", "height_var", "titles")),
}
assert tuple(KINDS) == TEXTURE_KINDS

TILING_KINDS: tuple[str, ...] = tuple(k for k, v in KINDS.items() if v.tiles)
"""Kinds whose textures tile seamlessly in both directions (``books`` tiles along x only)."""

PAINTING_EXTRA: dict[str, tuple[str, ...]] = {
    "colorfield": ("fields",),
    "geometric": ("variant",),
    "landscape": ("layers", "sun", "water"),
    "gradient": ("angle", "strokes"),
}


def sample_texture_params(kind: str, rng: np.random.Generator, palette: dict | None = None) -> dict:
    """Draw a texture recipe for ``kind`` from ``rng``.

    Args:
        kind: one of :data:`TEXTURE_KINDS`.
        rng: the generator to draw from (the only source of randomness).
        palette: optional colours as RGB floats in [0, 1]: ``"base"``, ``"accent"`` and
            (paintings, books) ``"colors"``; see the module docstring for what each kind
            does with them.  Missing entries get per-kind defaults.

    Returns:
        A canonical, JSON-serialisable dict (str / int / bool / lists / floats rounded to
        4 decimals) with a ``"seed"`` int in [0, 2**31 - 1] plus the kind's params, ready
        for :func:`make_texture`.  A JSON round trip returns an equal dict.
    """
    if kind not in KINDS:
        raise InputError(f"unknown texture kind {kind!r}; {kinds_hint()}")
    if not isinstance(rng, np.random.Generator):
        raise InputError(f"rng must be a numpy.random.Generator (got {type(rng).__name__})")
    base, acc, cols = read_palette(palette, kind)
    seed = int(rng.integers(0, 2**31))
    params = KINDS[kind].sample(rng, base, acc, cols)
    return canon({"seed": seed, **params})



def make_texture(kind: str, params: dict, size: int = 128) -> np.ndarray:
    """Render the recipe ``params`` (from :func:`sample_texture_params`) as an RGB image.

    Args:
        kind: one of :data:`TEXTURE_KINDS`.
        params: the recipe; must contain ``"seed"`` and the kind's params (see the module
            docstring).  Extra keys are ignored.
        size: edge length in pixels, an int in [8, 2048].

    Returns:
        ``uint8`` array of shape ``(size, size, 3)`` in RGB order.  Deterministic: the same
        (kind, params, size) always gives the same array.  Kinds in :data:`TILING_KINDS`
        tile seamlessly; ``books`` tiles along x.

    Raises:
        ValueError: unknown kind, bad size, missing or invalid params.
    """
    if kind not in KINDS:
        raise InputError(f"unknown texture kind {kind!r}; {kinds_hint()}")
    if isinstance(size, bool) or not isinstance(size, numbers.Integral):
        raise InputError(
            f"texture size must be an int in [{MIN_SIZE}, {MAX_SIZE}] (got {size!r}); {kinds_hint()}"
        )
    size = int(size)
    if not MIN_SIZE <= size <= MAX_SIZE:
        raise InputError(f"texture size must be in [{MIN_SIZE}, {MAX_SIZE}] (got {size}); {kinds_hint()}")
    if not isinstance(params, dict):
        raise InputError(f"params for {kind!r} must be a dict (got {type(params).__name__}); {kinds_hint()}")
    required = ("seed",) + KINDS[kind].required
    if kind == "painting" and params.get("style") in PAINTING_EXTRA:
        required = required + PAINTING_EXTRA[params["style"]]
    missing = [k for k in required if k not in params]
    if missing:
        raise InputError(
            f"params for texture {kind!r} missing required key(s) {missing}; "
            f"{kind!r} needs {list(required)}; {kinds_hint()}"
        )
    seed = params["seed"]
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= int(seed) < 2**63:
        raise InputError(
            f"params 'seed' for {kind!r} must be a non-negative int (got {seed!r}); {kinds_hint()}"
        )
    rng = np.random.default_rng(int(seed))
    img = KINDS[kind].render(Params(kind, params), size, rng)
    return to_uint8(np.asarray(img, dtype=np.float64))

