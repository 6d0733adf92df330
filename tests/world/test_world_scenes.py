"""Tests of autophoto.world.scenes (and the layout/furnishing it drives): determinism,
argument checking, the documented properties of every split scene."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from autophoto.world import (
    CATEGORIES,
    SPLITS,
    STRUCTURE_CATEGORIES,
    make_scene,
    parse_seeds,
    split_seeds,
)
from autophoto.world.geometry import FURNITURE_CATEGORIES

REPO = Path(__file__).resolve().parents[2]
DETERMINISM_KEYS = (("apartments", 0), ("apartments", 1003), ("lofts", 2001))
APARTMENT_KINDS = {"living", "bedroom", "kitchen", "office", "hallway"}
LOFT_KINDS = {"living_zone", "kitchen_zone", "dining_zone", "sleeping_zone", "work_zone"}
# categories that legitimately reach the walls or the ceiling (exempt from the in-room check)
ROOM_EXEMPT = {"wall", "floor", "ceiling", "window", "ceiling_light", "wall_art", "curtain"}


def _inter(a, b):
    """Extents (dx, dy) of the intersection of two (x0, y0, x1, y1) rects (<= 0: disjoint)."""
    return min(a[2], b[2]) - max(a[0], b[0]), min(a[3], b[3]) - max(a[1], b[1])


def _wall_core_boxes(scene):
    out = []
    for g in scene.desc.geoms:
        o = scene.objects[g.object_id]
        if o.category == "wall" and g.type == "box" and 2 * g.size[2] > 0.5:
            out.append((g.pos[0] - g.size[0], g.pos[1] - g.size[1], g.pos[0] + g.size[0], g.pos[1] + g.size[1]))
    return out


# ------------------------------------------------------------------------ determinism
_CHILD = r"""
import json, sys
from autophoto.world import make_scene
keys = json.loads(sys.argv[1])
out = {f"{f}/{s}": {"mjcf": make_scene(f, s).mjcf, "hash": make_scene(f, s).hash} for f, s in keys}
with open(sys.argv[2], "w") as fh:
    json.dump(out, fh)
"""


@pytest.mark.slow
@pytest.mark.parametrize("hashseed", ["0", "4242"])
def test_mjcf_and_hash_identical_in_a_fresh_process(tmp_path, hashseed):
    out_file = tmp_path / "scenes.json"
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONHASHSEED=hashseed)
    subprocess.run([sys.executable, "-c", _CHILD, json.dumps(DETERMINISM_KEYS), str(out_file)],
                   env=env, cwd=REPO, check=True, timeout=120)
    child = json.loads(out_file.read_text())
    for fam, seed in DETERMINISM_KEYS:
        scene = make_scene(fam, seed)
        got = child[f"{fam}/{seed}"]
        assert got["mjcf"] == scene.mjcf, f"{fam}/{seed}: MJCF differs between processes"
        assert got["hash"] == scene.hash


def test_hash_is_a_content_hash_and_differs_between_seeds():
    hashes = {make_scene("apartments", s).hash for s in range(6)}
    hashes |= {make_scene("lofts", s).hash for s in (2000, 2001, 2002)}
    assert len(hashes) == 9
    s = make_scene("apartments", 2)
    assert len(s.hash) == 16 and int(s.hash, 16) >= 0
    assert make_scene("apartments", 2) is s  # cached
    assert make_scene("apartments", np.int64(2)).hash == s.hash  # numpy ints are seeds too
    assert make_scene("apartments", 2).mjcf.startswith('<mujoco model="autophoto_apartments_2">')


def test_make_scene_rejects_unknown_family():
    with pytest.raises(ValueError, match="nope") as e:
        make_scene("nope", 0)
    assert "apartments" in str(e.value) and "lofts" in str(e.value)


@pytest.mark.parametrize("seed", [-1, -100, 1.5, 7.25, "3", None])
def test_make_scene_rejects_bad_seeds(seed):
    with pytest.raises(ValueError, match="seed"):
        make_scene("apartments", seed)


@pytest.mark.parametrize("seed", [0.0, 1.0, True])
def test_make_scene_rejects_non_int_seed_equal_to_a_cached_int_seed(seed):
    # The lru_cache key of make_scene('apartments', 1.0) equals that of seed 1 (1.0 == 1 == True):
    # the validation must not be skipped because a scene with an equal int seed is cached.
    make_scene("apartments", 0)
    make_scene("apartments", 1)
    with pytest.raises(ValueError, match="seed"):
        make_scene("apartments", seed)


def test_split_seeds():
    assert split_seeds("apartments/train") == ("apartments", tuple(range(0, 61)))
    assert split_seeds("apartments/test") == ("apartments", tuple(range(1000, 1020)))
    assert split_seeds("lofts/test") == ("lofts", tuple(range(2000, 2018)))
    assert split_seeds("apartments/val") == ("apartments", tuple(range(500, 520)))
    assert sum(len(seeds) for _, seeds in SPLITS.values()) == 119
    with pytest.raises(ValueError) as e:
        split_seeds("bad/split")
    msg = str(e.value)
    assert "bad/split" in msg
    for name in SPLITS:
        assert name in msg


@pytest.mark.parametrize("text, expected", [
    ("0-3", [0, 1, 2, 3]),
    ("1,5", [1, 5]),
    (" 1, 5 ,9", [1, 5, 9]),
    ("7", [7]),
    ("2-2", [2]),
    ("0-1,10-11", [0, 1, 10, 11]),
])
def test_parse_seeds(text, expected):
    assert parse_seeds(text) == expected


@pytest.mark.parametrize("text", ["", ",", "a", "3-1", "1.5", "1-", "1-2-3", "1,,x", "-"])
def test_parse_seeds_rejects_bad_input(text):
    with pytest.raises(ValueError, match="seed"):
        parse_seeds(text)


def test_metadata_and_compiled_model_agree_with_the_description():
    s = make_scene("apartments", 3)
    meta = json.loads(json.dumps(s.metadata()))  # JSON-serialisable
    assert meta["hash"] == s.hash and meta["family"] == "apartments" and meta["seed"] == 3
    assert meta["categories"] == list(CATEGORIES)
    assert [o["id"] for o in meta["objects"]] == list(range(len(s.objects)))
    assert len(meta["rooms"]) == len(s.rooms)
    for o in meta["objects"]:
        assert CATEGORIES[o["category_id"]] == o["category"]
    model = s.compile()
    assert model.ngeom == len(s.desc.geoms) == len(s.geom_object_id) == len(s.geom_category_id)
    assert s.geom_object_id.dtype == np.int32 and s.geom_category_id.dtype == np.int32
    for gid in range(0, model.ngeom, 7):
        oid = int(s.geom_object_id[gid])
        assert model.geom(gid).name == f"g{gid}_o{oid}_{s.objects[oid].category}"
        assert s.geom_category_id[gid] == CATEGORIES.index(s.objects[oid].category)


# -------------------------------------------------------------- every split scene
@pytest.mark.slow
def test_all_split_scenes_generate(split_scenes, split_scene_errors):
    assert not split_scene_errors, split_scene_errors
    assert len(split_scenes) == 119
    for (fam, seed), s in split_scenes.items():
        assert (s.family, s.seed) == (fam, seed)


@pytest.mark.slow
def test_all_split_scenes_have_the_documented_layout(split_scenes, world_navigator):
    for (fam, seed), s in split_scenes.items():
        name = f"{fam}/{seed}"
        kinds = [r.kind for r in s.rooms]
        assert len({r.name for r in s.rooms}) == len(s.rooms), name
        if fam == "apartments":
            assert 2 <= len(s.rooms) <= 5, name
            assert set(kinds) <= APARTMENT_KINDS, name
            assert "living" in kinds, name
            for r in s.rooms:
                assert all(2.5 <= v <= 6.1 for v in r.size), (name, r.name, r.size)
            assert 2.6 <= s.height <= 3.0, name
        else:
            assert 3 <= len(s.rooms) <= 4, name
            assert set(kinds) <= LOFT_KINDS and "living_zone" in kinds, name
        for r in s.rooms:
            x0, y0, x1, y1 = r.line_rect
            assert r.rect == pytest.approx((x0 + 0.05, y0 + 0.05, x1 - 0.05, y1 - 0.05), abs=1e-6), name
        nav = world_navigator(fam, seed)
        assert nav.navigable_area >= 8.0, (name, nav.navigable_area)
        for r in s.rooms:
            assert nav.room_navigable_area(r.name) >= 1.0, (name, r.name)


@pytest.mark.slow
def test_apartments_have_windows_and_doorways(split_scenes):
    for (fam, seed), s in split_scenes.items():
        if fam != "apartments":
            continue
        name = f"apartments/{seed}"
        assert len(s.plan.windows) >= 1, name
        assert len(s.plan.openings) >= len(s.rooms) - 1, name
        room_names = {r.name for r in s.rooms}
        linked = set()
        for o in s.plan.openings:
            assert o.b - o.a >= 0.9 - 1e-6, (name, o)
            assert set(o.rooms) <= room_names, name
            linked |= set(o.rooms)
        assert linked == room_names, name  # every room has a doorway
        meta = s.metadata()
        assert len(meta["windows"]) == len(s.plan.windows) and len(meta["openings"]) == len(s.plan.openings)


@pytest.mark.slow
def test_category_variety(split_scenes):
    from autophoto.world import furniture as F

    seen = set()
    for (fam, _), s in split_scenes.items():
        if fam == "apartments":
            seen |= {o.category for o in s.objects}
    furniture_seen = seen - set(STRUCTURE_CATEGORIES)
    assert len(furniture_seen) >= 15, sorted(furniture_seen)

    rng = np.random.default_rng(0)
    extra = {"rug": (2.0, 1.5), "curtain": (2.5,)}
    archetype_cats = set()
    for name, make in F.ARCHETYPES.items():
        piece = make(rng, *extra.get(name, ()))
        assert piece.category in FURNITURE_CATEGORIES, name
        assert piece.parts, name
        archetype_cats.add(piece.category)
    assert len(archetype_cats) >= 15, sorted(archetype_cats)


@pytest.mark.slow
def test_furniture_groups_are_complete(split_scenes):
    # Documented in autophoto.world.furnish: "table + chairs; desk + chair + shelf".
    missing = []
    for (fam, seed), s in split_scenes.items():
        for o in s.objects:
            in_room = {p.category for p in s.objects if p.room == o.room}
            if o.category == "dining_table" and not in_room & {"chair", "bench"}:
                missing.append(f"{fam}/{seed} {o.room}: dining table without chairs")
            if o.category == "desk" and "office_chair" not in in_room:
                missing.append(f"{fam}/{seed} {o.room}: desk without a chair")
    assert not missing, f"{len(missing)} incomplete groups, e.g. {missing[:4]}"


@pytest.mark.slow
def test_objects_lie_inside_their_rooms(split_scenes):
    tol = 0.06
    bad = []
    for (fam, seed), s in split_scenes.items():
        rooms = {r.name: r for r in s.rooms}
        for o in s.objects:
            if not o.room or o.category in ROOM_EXEMPT:
                continue
            x0, y0, x1, y1 = rooms[o.room].line_rect
            rects = [(o.aabb[0], o.aabb[1], o.aabb[3], o.aabb[4])]
            if o.footprint is not None:
                rects.append(tuple(o.footprint))
            for q in rects:
                if q[0] < x0 - tol or q[1] < y0 - tol or q[2] > x1 + tol or q[3] > y1 + tol:
                    bad.append((f"{fam}/{seed}", o.name, q, rooms[o.room].line_rect))
    assert not bad, bad[:5]


TUCKED_SEATS = {"chair", "office_chair", "bench", "stool"}
SEAT_HOSTS = {"dining_table", "desk", "kitchen_island"}


@pytest.mark.slow
def test_footprints_clear_walls_and_each_other(split_scenes):
    bad = []
    for (fam, seed), s in split_scenes.items():
        walls = _wall_core_boxes(s)
        assert walls
        blocking = [o for o in s.objects if o.footprint is not None]
        for o in blocking:
            f = o.footprint
            assert f[0] < f[2] and f[1] < f[3], o.name
            for w in walls:
                dx, dy = _inter(f, w)
                if dx > 1e-3 and dy > 1e-3:
                    bad.append((f"{fam}/{seed}", o.name, "wall", f, w))
        for i, a in enumerate(blocking):
            for b in blocking[i + 1:]:
                if a.room != b.room:
                    continue
                # seats tuck under their table or desk by design (furnish.RoomPlacer.fits(host=...))
                if {a.category, b.category} & TUCKED_SEATS and {a.category, b.category} & SEAT_HOSTS:
                    continue
                dx, dy = _inter(a.footprint, b.footprint)
                if dx > 0.01 and dy > 0.01:
                    bad.append((f"{fam}/{seed}", a.name, b.name, a.footprint, b.footprint))
    assert not bad, bad[:5]


@pytest.mark.slow
def test_everything_between_floor_and_ceiling(split_scenes):
    bad = []
    for (fam, seed), s in split_scenes.items():
        for o in s.objects:
            assert len(o.aabb) == 6 and all(o.aabb[i] <= o.aabb[i + 3] for i in range(3)), o.name
            if o.aabb[2] < -1e-3 or o.aabb[5] > s.height + 1e-3:
                bad.append((f"{fam}/{seed}", o.name, o.aabb[2], o.aabb[5], s.height))
    assert not bad, bad[:5]
