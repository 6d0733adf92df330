"""The homes' looks: world 2 (the default, every home autophoto builds) re-dresses world 1's
homes with more variety; world 1 is frozen (the pretraining sets); the validation split; sets
keyed by the scenes they were made from."""

from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest

from autophoto.world import SPLITS, make_scene, split_seeds
from autophoto.world.scenes import DEFAULT_WORLD, WORLDS, check_world
from autophoto.world.styles import MOODS, MOODS_W2, PALETTES, PALETTES_W2, moods, palettes

# world 1's content hashes, recorded before world 2 existed: world 2 must not change world 1
WORLD1_HASHES = {("apartments", 0): "ea757c5233a32feb", ("apartments", 7): "bc24171c03711da8",
                 ("apartments", 1003): "fbe4c4187c71a6cb", ("lofts", 2001): "4d6f188089c0f40a"}
TRAIN_SAMPLE = tuple(range(0, 61, 2))  # every other apartments/train seed


@pytest.fixture(scope="module")
def w2_train():
    return {s: make_scene("apartments", s, world=2) for s in TRAIN_SAMPLE}


def test_world1_is_frozen_and_world2_the_default():
    assert DEFAULT_WORLD == 2 and WORLDS == (1, 2)
    for (fam, seed), h in WORLD1_HASHES.items():
        assert make_scene(fam, seed, world=1).hash == h
        assert make_scene(fam, seed).hash == make_scene(fam, seed, world=2).hash
        assert make_scene(fam, seed).world == (1 if fam == "lofts" else 2)  # lofts: the same in both


def test_lofts_are_the_same_in_every_world():
    for seed in (2000, 2001, 2017):
        assert make_scene("lofts", seed, world=2).hash == make_scene("lofts", seed, world=1).hash
    assert make_scene("lofts", 2001, world=2).world == 1


@pytest.mark.slow
def test_world2_keeps_the_plan_and_redresses_the_home(w2_train):
    for seed in TRAIN_SAMPLE[:6]:
        a, b = make_scene("apartments", seed, world=1), w2_train[seed]
        assert b.world == 2 and b.hash != a.hash
        assert [(r.name, r.kind, r.rect) for r in a.rooms] == [(r.name, r.kind, r.rect) for r in b.rooms]
        assert b.metadata()["world"] == 2
        if not b.sparse and not a.sparse:  # the same furniture in the same places, other materials
            assert [(o.name, o.aabb) for o in a.objects] == [(o.name, o.aabb) for o in b.objects]


def test_world2_draws_every_look_and_mood_and_both_densities(w2_train):
    got_pal = Counter(s.palette for s in w2_train.values())
    got_mood = Counter(s.mood for s in w2_train.values())
    assert set(got_pal) == set(palettes("apartments", 2)) == set(PALETTES["apartments"]) | set(PALETTES_W2["apartments"])
    assert set(got_mood) == set(moods("apartments", 2)) == set(MOODS["apartments"]) | set(MOODS_W2["apartments"])
    assert 0 < sum(s.sparse for s in w2_train.values()) < len(w2_train)
    kinds = Counter(t.kind for s in w2_train.values() for t in s.desc.textures.values())
    assert kinds["brick"] > 0 and kinds["concrete"] > 0
    # world 1 never shows them: its apartments have three palettes and three moods
    w1 = [make_scene("apartments", s, world=1) for s in TRAIN_SAMPLE[:10]]
    assert {s.palette for s in w1} <= set(PALETTES["apartments"])
    assert not any(t.kind == "brick" for s in w1 for t in s.desc.textures.values())


def test_world2_spans_dark_to_bright_lighting(w2_train):
    """The dimmer and the moods give ambient light from night-dark to daylight."""
    amb = [s.desc.ambient[0] for s in w2_train.values()]
    assert min(amb) < 0.2 < 0.4 < max(amb)


def test_world2_scenes_are_deterministic():
    a = make_scene("apartments", 3, world=2)
    from autophoto.world import scenes

    scenes._make_scene.cache_clear()
    assert make_scene("apartments", 3, world=2).mjcf == a.mjcf


@pytest.mark.parametrize("bad", [0, 3, "2", 1.0, True, None.__class__])
def test_unknown_world_is_refused_naming_the_worlds(bad):
    with pytest.raises(ValueError, match="worlds are 1, 2"):
        make_scene("apartments", 1, world=bad)
    assert check_world(None) == DEFAULT_WORLD


def test_validation_split_is_disjoint_from_train_and_test():
    fam, val = split_seeds("apartments/val")
    assert fam == "apartments" and len(val) == 20
    for other in ("apartments/train", "apartments/test"):
        assert not set(val) & set(SPLITS[other][1])


def test_the_env_builds_the_default_world(scorer):
    from autophoto.env import EnvConfig
    from autophoto.env.photo_env import AutoPhotoEnv

    env = AutoPhotoEnv(EnvConfig(scenes=[("apartments", 3)], bank_size=40, tau_k=10), scorer=scorer)
    try:
        env.reset(seed=0)
        assert env.scene.hash == make_scene("apartments", 3, world=2).hash
    finally:
        env.close()


@pytest.mark.slow
def test_a_set_is_keyed_by_its_scenes(tmp_path):
    """A set made from world 1's scenes (the pretraining sets) is not reused for the homes as built
    now (nor silently rebuilt)."""
    from autophoto.aesthetics.datagen import make_ava_like

    out = tmp_path / "ava"
    make_ava_like(out, 6, "apartments/train", max_scenes=2, progress=False, world=1)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["world"] == 1
    assert meta["scene_hashes"] == [make_scene("apartments", s, world=1).hash for s in meta["scene_seeds"]]
    assert make_ava_like(out, 6, "apartments/train", max_scenes=2, progress=False, world=1)["skipped"]
    with pytest.raises(FileExistsError, match="other scenes"):
        make_ava_like(out, 6, "apartments/train", max_scenes=2, progress=False)
    # an old set without scene hashes is not trusted either
    del meta["scene_hashes"]
    (out / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(FileExistsError, match="before sets were keyed by scene"):
        make_ava_like(out, 6, "apartments/train", max_scenes=2, progress=False, world=1)
    r = make_ava_like(out, 6, "apartments/train", max_scenes=2, progress=False, overwrite=True)
    assert not r["skipped"]
    assert json.loads((out / "meta.json").read_text())["world"] == 2
    side = [json.loads(line) for line in (out / "views.jsonl").read_text().splitlines()]
    assert {v["scene_hash"] for v in side} <= {make_scene("apartments", s, world=2).hash for s in meta["scene_seeds"]}
    assert np.isfinite([v["score"] for v in side]).all()


@pytest.mark.slow
def test_every_world2_split_apartment_generates_and_is_navigable():
    """make_scene raises when a home cannot be furnished navigably: every split seed must pass."""
    from autophoto.world.navigation import Navigator
    from autophoto.world.scenes import MIN_NAVIGABLE_AREA_M2

    for split in ("apartments/train", "apartments/val", "apartments/test"):
        fam, seeds = split_seeds(split)
        for s in seeds:
            scene = make_scene(fam, s, world=2)
            assert Navigator(scene).navigable_area >= MIN_NAVIGABLE_AREA_M2, scene
