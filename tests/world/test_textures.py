"""Tests for autophoto.world.textures (procedural texture recipes and rendering)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autophoto.world.textures import (
    TEXTURE_KINDS,
    TILING_KINDS,
    make_texture,
    sample_texture_params,
)

REQUIRED_KINDS = (
    "wood",
    "fabric",
    "tiles",
    "carpet",
    "wallpaper",
    "concrete",
    "plaster",
    "marble",
    "metal",
    "painting",
    "sky",
    "books",
)
# kinds whose palette "base" is the dominant surface colour
BASE_COLOUR_KINDS = (
    "wood",
    "fabric",
    "tiles",
    "carpet",
    "wallpaper",
    "concrete",
    "plaster",
    "marble",
    "metal",
)


def params_for(kind: str, seed: int, palette: dict | None = None) -> dict:
    return sample_texture_params(kind, np.random.default_rng(seed), palette)


def luminance(img: np.ndarray) -> np.ndarray:
    f = img.astype(np.float64)
    return 0.299 * f[..., 0] + 0.587 * f[..., 1] + 0.114 * f[..., 2]


# ----------------------------------------------------------------------------- seam check


def seam_ratio(img: np.ndarray, axis: int, block: int = 1) -> float:
    """How much the wrap-around seam stands out: mean |first - last| line difference divided by
    the largest mean difference between adjacent interior lines (``axis`` 1: columns, 0: rows).

    The image is first averaged over ``block`` x ``block`` cells so that fine per-pixel noise
    (which makes every adjacent pair differ) does not hide a mismatch of the larger structure.
    For a seamless texture the wrap pair is just one more adjacent pair (ratio about 1 or
    below); for a texture that does not tile it is an outlier.
    """
    a = img.astype(np.float64)
    if axis == 0:
        a = a.transpose(1, 0, 2)
    if block > 1:
        h, w = a.shape[:2]
        a = a[: h - h % block, : w - w % block]
        a = a.reshape(h // block, block, w // block, block, 3).mean(axis=(1, 3))
    interior = np.abs(np.diff(a, axis=1)).mean(axis=(0, 2))
    edge = np.abs(a[:, 0] - a[:, -1]).mean()
    return float(edge / (interior.max() + 0.5))


SEAM_LIMIT = 2.0


def seam_score(img: np.ndarray, axes=(0, 1)) -> float:
    return max(seam_ratio(img, ax, b) for ax in axes for b in (1, 4))


def test_seam_check_rejects_a_linear_gradient():
    s = 128
    ramp = np.linspace(0, 255, s)
    horiz = np.tile(ramp[None, :, None], (s, 1, 3)).astype(np.uint8)
    vert = horiz.transpose(1, 0, 2).copy()
    assert seam_ratio(horiz, axis=1) > 10 * SEAM_LIMIT
    assert seam_ratio(vert, axis=0) > 10 * SEAM_LIMIT
    assert seam_score(horiz) > SEAM_LIMIT and seam_score(vert) > SEAM_LIMIT
    # the gradient is constant along the other axis, which is (trivially) seamless
    assert seam_ratio(horiz, axis=0) < 1.0


def test_seam_check_rejects_non_periodic_noise():
    rng = np.random.default_rng(0)
    for sigma in (2.0, 4.0, 8.0):
        n = cv2.GaussianBlur(rng.standard_normal((128, 128)).astype(np.float32), (0, 0), sigma)
        img = np.repeat((((n - n.min()) / np.ptp(n)) * 255).astype(np.uint8)[..., None], 3, axis=2)
        assert seam_score(img) > SEAM_LIMIT, sigma
        # ... while the same noise made periodic (2x2 mirror tile) passes
        mirrored = np.concatenate([img, img[:, ::-1]], axis=1)
        mirrored = np.concatenate([mirrored, mirrored[::-1]], axis=0)
        assert seam_score(mirrored) < SEAM_LIMIT


def test_seam_check_rejects_a_crop_of_a_tiling_texture():
    # a crop of a seamless texture is no longer seamless
    for seed in range(3):
        full = make_texture("metal", params_for("metal", seed), 160)
        assert seam_score(full) < SEAM_LIMIT
        assert seam_score(full[16:144, 5:133]) > SEAM_LIMIT


@pytest.mark.parametrize("kind", TILING_KINDS)
@pytest.mark.parametrize("size", [64, 128])
def test_repeating_kinds_tile_seamlessly(kind, size):
    for seed in range(6):
        img = make_texture(kind, params_for(kind, seed), size)
        for axis in (0, 1):
            for block in (1, 4):
                r = seam_ratio(img, axis, block)
                assert r < SEAM_LIMIT, (kind, seed, axis, block, r)


def test_books_tile_horizontally():
    for seed in range(6):
        img = make_texture("books", params_for("books", seed), 128)
        assert seam_score(img, axes=(1,)) < SEAM_LIMIT


def test_tiling_kinds_listed():
    assert set(TILING_KINDS) <= set(TEXTURE_KINDS)
    assert {"painting", "sky", "books"}.isdisjoint(TILING_KINDS)


# ----------------------------------------------------------------------------- basics


def test_all_required_kinds_present():
    assert set(REQUIRED_KINDS) <= set(TEXTURE_KINDS)
    assert len(set(TEXTURE_KINDS)) == len(TEXTURE_KINDS)


@pytest.mark.parametrize("kind", TEXTURE_KINDS)
def test_shape_dtype_and_determinism(kind):
    for seed in range(3):
        p = params_for(kind, seed)
        a = make_texture(kind, p, 64)
        assert a.shape == (64, 64, 3)
        assert a.dtype == np.uint8
        b = make_texture(kind, p, 64)
        assert np.array_equal(a, b)
        # not a flat colour
        assert a.astype(float).std() > 1.0
        # default size
        assert make_texture(kind, p).shape == (128, 128, 3)
        # a different seed gives a different texture
        q = dict(p, seed=p["seed"] + 1)
        assert not np.array_equal(a, make_texture(kind, q, 64))


@pytest.mark.parametrize("kind", TEXTURE_KINDS)
def test_odd_and_extreme_sizes(kind):
    p = params_for(kind, 7)
    for size in (8, 37, 200):
        assert make_texture(kind, p, size).shape == (size, size, 3)
    assert make_texture(kind, p, np.int64(16)).shape == (16, 16, 3)


@pytest.mark.parametrize("kind", TEXTURE_KINDS)
def test_make_texture_does_not_mutate_params(kind):
    p = params_for(kind, 3)
    before = json.dumps(p, sort_keys=True)
    make_texture(kind, p, 32)
    assert json.dumps(p, sort_keys=True) == before


def _assert_canonical(obj, path="params"):
    if isinstance(obj, dict):
        for k, v in obj.items():
            assert isinstance(k, str), path
            _assert_canonical(v, f"{path}.{k}")
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            _assert_canonical(v, f"{path}[{i}]")
    elif isinstance(obj, float):
        assert type(obj) is float, path
        assert round(obj, 4) == obj, (path, obj)
    else:
        assert type(obj) in (str, int, bool), (path, type(obj))


@pytest.mark.parametrize("kind", TEXTURE_KINDS)
def test_params_canonical_and_json_roundtrip(kind):
    for seed in range(4):
        p = params_for(kind, seed)
        _assert_canonical(p)
        assert type(p["seed"]) is int and 0 <= p["seed"] <= 2**31 - 1
        q = json.loads(json.dumps(p))
        assert q == p
        assert np.array_equal(make_texture(kind, p, 48), make_texture(kind, q, 48))


@pytest.mark.parametrize("kind", TEXTURE_KINDS)
def test_sampling_is_deterministic_and_varied(kind):
    assert params_for(kind, 11) == params_for(kind, 11)
    recipes = {json.dumps(params_for(kind, s), sort_keys=True) for s in range(8)}
    assert len(recipes) == 8


def test_sampler_uses_only_the_given_rng():
    np.random.seed(0)
    a = params_for("wood", 5)
    np.random.seed(1)
    b = params_for("wood", 5)
    assert a == b
    np.random.seed(0)
    before = np.random.random()
    np.random.seed(0)
    make_texture("marble", params_for("marble", 1), 32)
    assert np.random.random() == before  # the global RNG was not touched


@settings(max_examples=25, deadline=None)
@given(kind=st.sampled_from(TEXTURE_KINDS), seed=st.integers(0, 2**32 - 1), size=st.integers(8, 40))
def test_any_sampled_recipe_renders(kind, seed, size):
    p = params_for(kind, seed)
    img = make_texture(kind, p, size)
    assert img.shape == (size, size, 3) and img.dtype == np.uint8
    assert json.loads(json.dumps(p)) == p


# ----------------------------------------------------------------------------- kind specifics


def test_sky_is_bright():
    for seed in range(25):
        p = params_for("sky", seed)
        img = make_texture("sky", p, 128)
        assert luminance(img).mean() > 170, (seed, p)
        # blue-ish at the top, lighter toward the horizon (above any skyline)
        top = img[:8].reshape(-1, 3).mean(0)
        assert top[2] > top[0]


def test_painting_styles_all_reachable_and_render():
    styles, variants = set(), set()
    for seed in range(200):
        p = params_for("painting", seed)
        styles.add(p["style"])
        if p["style"] == "geometric":
            variants.add(p["variant"])
        if len(styles) == 4 and len(variants) == 2:
            break
    assert styles == {"colorfield", "geometric", "landscape", "gradient"}
    assert variants == {"grid", "shapes"}


@pytest.mark.parametrize("style", ["colorfield", "geometric", "landscape", "gradient"])
def test_painting_styles_have_contrast(style):
    found = 0
    for seed in range(200):
        p = params_for("painting", seed)
        if p["style"] != style:
            continue
        img = make_texture("painting", p, 96)
        # artwork, not a flat swatch: clear tonal range
        lum = luminance(img)
        assert np.percentile(lum, 95) - np.percentile(lum, 5) > 25, p
        found += 1
        if found == 3:
            break
    assert found == 3


def test_wood_planks_have_seams_and_plain_grain_does_not():
    p = params_for("wood", 0)
    planked = make_texture("wood", dict(p, planks=True, rows=4, joints=1), 128)
    plain = make_texture("wood", dict(p, planks=False), 128)
    # plank rows: mean luminance per image row dips at the seams between rows
    prof = luminance(planked).mean(axis=1)
    assert prof.min() < np.median(prof) * 0.85
    prof_plain = luminance(plain).mean(axis=1)
    assert prof_plain.min() > np.median(prof_plain) * 0.85


def test_tiles_grout_grid_follows_count():
    p = params_for("tiles", 0)
    base = [0.2, 0.3, 0.6]
    img = make_texture("tiles", dict(p, base=base, accent=[0.95, 0.95, 0.95], count=4, checker=False), 128)
    col = luminance(img).mean(axis=0)
    # grout (bright) at x = 0, 32, 64, 96 (pixels either side of each line)
    bright = np.sort(np.argsort(col)[-8:])
    assert set(bright) <= {0, 1, 31, 32, 33, 63, 64, 65, 95, 96, 97, 127}


def test_palette_base_colour_dominates():
    red = {"base": [0.8, 0.12, 0.1]}
    green = {"base": [0.15, 0.65, 0.2]}
    for kind in BASE_COLOUR_KINDS:
        for seed in range(3):
            m = make_texture(kind, params_for(kind, seed, red), 64).reshape(-1, 3).mean(0)
            assert m[0] > m[1] + 30 and m[0] > m[2] + 30, (kind, seed, m)
            m = make_texture(kind, params_for(kind, seed, green), 64).reshape(-1, 3).mean(0)
            assert m[1] > m[0] + 20 and m[1] > m[2] + 20, (kind, seed, m)


def test_palette_base_and_accent_are_stored():
    pal = {"base": [0.8, 0.1, 0.1], "accent": [0.1, 0.1, 0.7]}
    for kind in ("wood", "fabric", "tiles", "carpet", "wallpaper", "marble"):
        p = params_for(kind, 0, pal)
        assert p["base"] == [0.8, 0.1, 0.1]
        assert p["accent"] == [0.1, 0.1, 0.7]
    p = params_for("sky", 0, {"base": [0.3, 0.5, 0.9], "accent": [0.9, 0.9, 1.0]})
    assert p["zenith"] == [0.3, 0.5, 0.9] and p["horizon"] == [0.9, 0.9, 1.0]


def test_palette_colors_drive_paintings_and_books():
    blues = {"colors": [[0.1, 0.2, 0.7], [0.2, 0.4, 0.9], [0.05, 0.1, 0.4]], "base": [0.1, 0.15, 0.5]}
    for seed in range(6):
        p = params_for("painting", seed, blues)
        m = make_texture("painting", p, 64).reshape(-1, 3).mean(0)
        assert m[2] > m[0] + 30 and m[2] > m[1], (p["style"], m)
        b = params_for("books", seed, {"colors": blues["colors"]})
        assert b["colors"] == blues["colors"]
        m = make_texture("books", b, 64).reshape(-1, 3).mean(0)
        assert m[2] > m[0] and m[2] > m[1]


def test_default_woods_look_like_wood():
    for seed in range(10):
        m = make_texture("wood", params_for("wood", seed), 64).reshape(-1, 3).mean(0)
        assert m[0] >= m[1] >= m[2] - 2, m  # warm: R >= G >= B


# ----------------------------------------------------------------------------- errors


def test_unknown_kind_raises_with_valid_kinds():
    for fn in (
        lambda: make_texture("granite", {"seed": 1}, 64),
        lambda: sample_texture_params("granite", np.random.default_rng(0)),
    ):
        with pytest.raises(ValueError) as e:
            fn()
        msg = str(e.value)
        assert "granite" in msg
        for k in TEXTURE_KINDS:
            assert k in msg


@pytest.mark.parametrize("size", [7, 0, -5, 2049, 4096, 64.0, "64", None, True])
def test_bad_size_raises(size):
    p = params_for("wood", 0)
    with pytest.raises(ValueError, match="size"):
        make_texture("wood", p, size)


@pytest.mark.parametrize("kind", TEXTURE_KINDS)
def test_missing_key_raises_naming_it(kind):
    p = params_for(kind, 0)
    for key in p:
        q = {k: v for k, v in p.items() if k != key}
        with pytest.raises(ValueError) as e:
            make_texture(kind, q, 32)
        assert repr(key) in str(e.value) or key in str(e.value)
        assert "valid kinds" in str(e.value)


def test_bad_param_values_raise():
    p = params_for("tiles", 0)
    with pytest.raises(ValueError, match="count"):
        make_texture("tiles", dict(p, count=12), 32)
    with pytest.raises(ValueError, match="even"):
        make_texture("tiles", dict(p, count=3, checker=True), 32)
    with pytest.raises(ValueError, match="base"):
        make_texture("tiles", dict(p, base=[1.5, 0, 0]), 32)
    w = params_for("wood", 0)
    with pytest.raises(ValueError, match="planks"):
        make_texture("wood", dict(w, planks="yes"), 32)
    c = params_for("carpet", 0)
    with pytest.raises(ValueError, match="pattern"):
        make_texture("carpet", dict(c, pattern="paisley"), 32)
    with pytest.raises(ValueError, match="params"):
        make_texture("wood", [1, 2], 32)
    with pytest.raises(ValueError, match="seed"):
        make_texture("wood", dict(w, seed=-1), 32)


def test_bad_palette_raises():
    with pytest.raises(ValueError, match="base"):
        sample_texture_params("wood", np.random.default_rng(0), {"base": [1.2, 0.0, 0.0]})
    with pytest.raises(ValueError, match="accent"):
        sample_texture_params("fabric", np.random.default_rng(0), {"accent": [0.1, 0.2]})
    with pytest.raises(ValueError):
        sample_texture_params("wood", np.random.default_rng(0), "red")
