"""Procedural furnished homes: ``make_scene(family, seed) -> Scene``.

Two families:

* ``apartments`` (our stand-in for Gibson): 2-5 rooms (living room, bedroom,
  kitchen/dining, office, hallway) joined by doorways, windows on exterior walls, warm,
  modern or colourful palettes, three lighting moods (daylight, evening, mixed).
* ``lofts`` (our stand-in for Replica, used for cross-dataset evaluation only): one
  open-plan space of 3-4 zones with partial partitions forming alcoves, tall ceilings
  with exposed beams, big steel-framed windows, industrial or Scandinavian materials,
  other moods (overcast, golden hour, night).

A scene is plain data turned into MJCF text; the same (family, seed) gives
byte-identical MJCF on every machine, and :attr:`Scene.hash` is a content hash of that
text plus the texture recipes.
"""

from __future__ import annotations

import functools
import hashlib
import json
from dataclasses import dataclass

import numpy as np

from ..constants import MAX_SEED
from ..errors import InputError
from .geometry import CATEGORIES, CATEGORY_ID, SceneDescription
from .layout import FloorPlan, apartment_plan, loft_plan
from .styles import DIMMER_W2, MOODS, Style, add_lights, dimmed
from .styles import moods as styles_moods

FAMILIES = ("apartments", "lofts")

SPLITS = {
    "apartments/train": ("apartments", tuple(range(0, 61))),
    # for every recipe choice (iterations, learning rate, budgets, thresholds): in neither train nor test
    "apartments/val": ("apartments", tuple(range(500, 520))),
    "apartments/test": ("apartments", tuple(range(1000, 1020))),
    "lofts/test": ("lofts", tuple(range(2000, 2018))),
}

MAX_SEEDS = 1000  # most seeds one list may name (a typo such as 1-99999999 would queue 10^8 scenes)
GENERATOR_VERSION = 1  # world 1's generator; bump only when a change alters the scenes world 1 produces

#: The looks a seed can be built in. World 2 is the world: every scene autophoto makes, trains
#: and evaluates in. World 1, the original homes the first models were pretrained in, survives
#: here and in the data generator only, frozen (its scene hashes stay pinned by the tests), for
#: the chain's pretraining stage (``autophoto reproduce``). World 2 keeps world 1's floor plans
#: and furniture and re-dresses them with more variety of looks: apartments also draw dark and
#: urban palettes (concrete, painted brick, black steel, dark woods), overcast, dusk and night
#: moods, a dimmer on every light and sparse furnishing a quarter of the time. Lofts are the same
#: in both (the unseen family).
WORLDS = (1, 2)
DEFAULT_WORLD = 2
SPARSE_W2 = 0.25  # world 2: share of apartments furnished sparsely from the first attempt


def check_world(world) -> int:
    """``world`` as an int of :data:`WORLDS` (None: :data:`DEFAULT_WORLD`), else ValueError."""
    if world is None:
        return DEFAULT_WORLD
    if isinstance(world, (bool, np.bool_)) or not isinstance(world, (int, np.integer)) or int(world) not in WORLDS:
        raise InputError(f"unknown world {world!r}; worlds are {', '.join(map(str, WORLDS))} "
                         f"(1: the original homes, 2: the same homes with more variety of looks)")
    return int(world)


def family_world(family: str, world) -> int:
    """The world ``family``'s scenes are built in when ``world`` is asked for: lofts, the unseen
    family, are the same in every world (world 1's)."""
    world = check_world(world)
    return 1 if family == "lofts" else world


def split_seeds(split: str) -> tuple[str, tuple[int, ...]]:
    """``(family, seeds)`` of a named split such as ``'apartments/train'``."""
    try:
        return SPLITS[split]
    except KeyError:
        raise InputError(f"unknown split {split!r}; known splits: {', '.join(SPLITS)}") from None


def split_scenes(text: str) -> list[tuple[str, int]]:
    """``[(family, seed)]`` of a split name (``'apartments/test'``) or of ``'family/seeds'``
    (``'lofts/2000-2003'``, the seeds as :func:`parse_seeds` reads them); ValueError naming the
    known splits otherwise."""
    text = str(text)
    if text in SPLITS:
        family, seeds = SPLITS[text]
        return [(family, int(s)) for s in seeds]
    family, sep, seeds = text.partition("/")
    if not sep or family not in FAMILIES or not seeds.strip() or not set(seeds) <= set("0123456789-, "):
        raise InputError(f"unknown split {text!r}; known: {', '.join(SPLITS)}, or FAMILY/SEEDS with FAMILY one of "
                         f"{', '.join(FAMILIES)} (e.g. lofts/2000-2003)")
    return [(family, s) for s in parse_seeds(seeds)]


def _seed_ranges(text: str) -> list[tuple[int, int]]:
    """'0-7,9' -> [(0, 7), (9, 9)] (ValueError on anything else)."""
    out = []
    for part in str(text).split(","):
        part = part.strip()
        if "-" in part[1:] and not part.startswith("-"):
            a, b = (int(v) for v in part.split("-", 1))
            if b < a:
                raise InputError(part)
            out.append((a, b))
        elif part:
            out.append((int(part), int(part)))
    return out


def parse_seeds(text: str, max_seeds: int = MAX_SEEDS) -> list[int]:
    """'0-7' -> [0..7]; '1,5,9' -> [1, 5, 9]; '3' -> [3]. Seeds are integers in [0, MAX_SEED]
    (what :func:`make_scene` accepts), at most ``max_seeds`` of them."""
    try:
        ranges = _seed_ranges(text)
    except ValueError:
        raise InputError(f"bad seed list {text!r}: use 'A-B', 'A,B,C' or a single integer") from None
    if ranges and max(b for _, b in ranges) > MAX_SEED:
        raise InputError(f"bad seed list {text!r}: seeds are integers in [0, {MAX_SEED}]")
    n = sum(b - a + 1 for a, b in ranges)
    if not n:
        raise InputError(f"bad seed list {text!r}: no seeds")
    if n > max_seeds:
        raise InputError(f"seed list {text!r} names {n} seeds; at most {max_seeds} at a time (split the run)")
    if min(a for a, _ in ranges) < 0:
        raise InputError(f"bad seed list {text!r}: seeds are integers in [0, {MAX_SEED}]")
    return [s for a, b in ranges for s in range(a, b + 1)]


@dataclass
class Scene:
    """A generated home: family, seed and world, its floor plan and MuJoCo scene description, lighting mood,
    palette and furnishing density, and a content hash (see :func:`make_scene`)."""
    family: str
    seed: int
    plan: FloorPlan
    desc: SceneDescription
    mood: str
    palette: str
    world: int = 1
    sparse: bool = False

    # -- identity --------------------------------------------------------------------------
    @functools.cached_property
    def mjcf(self) -> str:
        return self.desc.to_mjcf(f"autophoto_{self.family}_{self.seed}")

    @functools.cached_property
    def hash(self) -> str:
        h = hashlib.sha256()
        h.update(self.mjcf.encode())
        rec = {n: [t.kind, t.params, t.size, t.mjtype] for n, t in self.desc.textures.items()}
        h.update(json.dumps(rec, sort_keys=True, separators=(",", ":")).encode())
        return h.hexdigest()[:16]

    @property
    def name(self) -> str:
        return f"{self.family}/{self.seed}"

    # -- contents --------------------------------------------------------------------------
    @property
    def rooms(self):
        return self.plan.rooms

    @property
    def objects(self):
        return self.desc.objects

    @property
    def bounds(self) -> tuple:
        return self.plan.bounds

    @property
    def height(self) -> float:
        return self.plan.height

    @functools.cached_property
    def geom_object_id(self) -> np.ndarray:
        """Object id of every geom, indexed by MuJoCo geom id."""
        return np.array([g.object_id for g in self.desc.geoms], dtype=np.int32)

    @functools.cached_property
    def geom_category_id(self) -> np.ndarray:
        cat = np.array([o.category_id for o in self.desc.objects], dtype=np.int32)
        return cat[self.geom_object_id]

    @functools.cached_property
    def object_category_id(self) -> np.ndarray:
        return np.array([o.category_id for o in self.desc.objects], dtype=np.int32)

    def assets(self) -> dict[str, bytes]:
        """PNG bytes of every texture, keyed by the file name used in the MJCF."""
        return _assets(self)

    def compile(self):
        """A fresh :class:`mujoco.MjModel` of the scene."""
        from ._mujoco import import_mujoco

        return import_mujoco().MjModel.from_xml_string(self.mjcf, assets=self.assets())

    def metadata(self) -> dict:
        """JSON-serialisable description: rooms, objects with boxes, openings, windows."""
        return {
            "family": self.family,
            "seed": self.seed,
            "hash": self.hash,
            "generator_version": GENERATOR_VERSION,
            "world": self.world,
            "sparse": self.sparse,
            "mood": self.mood,
            "palette": self.palette,
            "bounds": list(self.bounds),
            "height": self.height,
            "rooms": [{"name": r.name, "kind": r.kind, "rect": list(r.rect)} for r in self.rooms],
            "openings": [
                {"axis": o.axis, "coord": o.coord, "a": o.a, "b": o.b, "rooms": list(o.rooms), "framed": o.framed}
                for o in self.plan.openings
            ],
            "windows": [
                {"axis": w.axis, "coord": w.coord, "a": w.a, "b": w.b, "sill": w.sill, "top": w.top, "room": w.room}
                for w in self.plan.windows
            ],
            "categories": list(CATEGORIES),
            "objects": [
                {"id": o.id, "name": o.name, "category": o.category, "category_id": o.category_id, "room": o.room,
                 "aabb": list(o.aabb), "footprint": list(o.footprint) if o.footprint else None}
                for o in self.objects
            ],
        }

    def __repr__(self) -> str:
        n = sum(1 for o in self.objects if o.category not in ("wall", "floor", "ceiling", "door_frame", "window"))
        return (f"Scene({self.name}, {len(self.rooms)} rooms, {n} furniture/decor objects, "
                f"{len(self.desc.geoms)} geoms, mood={self.mood}, palette={self.palette}, hash={self.hash})")


def _assets(scene: Scene) -> dict[str, bytes]:
    key = scene.hash
    if key in _ASSET_CACHE:
        return _ASSET_CACHE[key]
    import cv2

    from . import textures as tx

    out = {}
    for name, t in scene.desc.textures.items():
        img = tx.make_texture(t.kind, t.params, t.size)
        ok, png = cv2.imencode(".png", np.ascontiguousarray(img[:, :, ::-1]))
        if not ok:
            raise RuntimeError(f"could not encode texture {name}")
        out[f"{name}.png"] = png.tobytes()
    if len(_ASSET_CACHE) > 8:
        _ASSET_CACHE.pop(next(iter(_ASSET_CACHE)))
    _ASSET_CACHE[key] = out
    return out


_ASSET_CACHE: dict[str, dict[str, bytes]] = {}


def make_scene(family: str, seed: int, world: int | None = None) -> Scene:
    """Generate the scene of ``family`` and ``seed`` in ``world`` (default :data:`DEFAULT_WORLD`;
    see :data:`WORLDS`). Deterministic and cached."""
    if family not in FAMILIES:
        raise InputError(f"unknown scene family {family!r}; known families: {', '.join(FAMILIES)}")
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= MAX_SEED:
        raise InputError(f"seed must be an integer in [0, {MAX_SEED}], got {seed!r}")
    return _make_scene(family, int(seed), family_world(family, world))


@functools.lru_cache(maxsize=16)
def _make_scene(family: str, seed: int, world: int = 1) -> Scene:

    ss = np.random.SeedSequence([GENERATOR_VERSION, FAMILIES.index(family), seed])
    s_plan, s_style, s_furn, s_light = ss.spawn(4)
    r_plan = np.random.default_rng(s_plan)
    plan = apartment_plan(r_plan) if family == "apartments" else loft_plan(r_plan)
    moods = MOODS[family]
    sparse_first, dimmer = False, None
    if world >= 2:
        # world 2 keeps world 1's plan and furnishing draws (the same homes) and re-dresses them
        # from a seed of its own: the look, the mood, the dimmer and the furnishing density
        s_style, s_light = np.random.SeedSequence([world, FAMILIES.index(family), seed]).spawn(2)
        moods = styles_moods(family, world)
    r_light = np.random.default_rng(s_light)
    mood_name = sorted(moods)[int(r_light.integers(0, len(moods)))]
    light_seed = int(r_light.integers(0, 2**31 - 1))
    mood = moods[mood_name]
    if world >= 2:
        dimmer = float(r_light.uniform(*DIMMER_W2))
        mood = dimmed(mood, dimmer)
        sparse_first = bool(r_light.random() < SPARSE_W2)
    # Furnishing is redrawn (same plan, same look) until the home is navigable: every
    # room reachable and enough free floor. The attempt index is part of the recipe.
    for attempt, s_f in enumerate(s_furn.spawn(MAX_FURNISH_ATTEMPTS)):
        scene = _build(family, seed, plan, mood, mood_name, np.random.default_rng(s_style),
                       np.random.default_rng(s_f), np.random.default_rng(light_seed), attempt, world, sparse_first)
        if _navigable_enough(scene):
            return scene
    raise RuntimeError(f"scene {family}/{seed} is not navigable after {MAX_FURNISH_ATTEMPTS} furnishing attempts "
                       "(a generator bug: please report the family and seed)")


MAX_FURNISH_ATTEMPTS = 12
MIN_NAVIGABLE_AREA_M2 = 8.0
MIN_ROOM_NAVIGABLE_M2 = 1.0


def _build(family, seed, plan, mood, mood_name, r_style, r_furn, r_light, attempt, world=1,
           sparse_first=False) -> Scene:
    from .furnish import add_beams, furnish
    from .structure import build_structure

    desc = SceneDescription()
    desc.extent = 20.0  # > the diagonal of the largest home: everything inside the far plane
    style = Style(desc, family, r_style, mood, world)
    wall_mats = {r.name: style.wall(r.kind) for r in plan.rooms}
    floor_mats = {r.name: style.floor(r.kind) for r in plan.rooms}
    build_structure(desc, plan, style, wall_mats, floor_mats)
    if family == "lofts":
        add_beams(desc, style, plan, r_furn)
    sparse = sparse_first or attempt >= MAX_FURNISH_ATTEMPTS // 2
    furnish(desc, style, plan, r_furn, sparse=sparse)
    add_lights(desc, mood, plan.rooms, plan.height, r_light)
    desc.finalize()
    return Scene(family, seed, plan, desc, mood_name, style.palette_name, world, sparse)


def _navigable_enough(scene: Scene) -> bool:
    from .navigation import Navigator

    nav = Navigator(scene)
    if nav.navigable_area < MIN_NAVIGABLE_AREA_M2:
        return False
    return all(nav.room_navigable_area(r.name) >= MIN_ROOM_NAVIGABLE_M2 for r in scene.rooms)


def category_names() -> tuple[str, ...]:
    return CATEGORIES


__all__ = ["Scene", "make_scene", "split_seeds", "split_scenes", "parse_seeds", "check_world", "family_world", "MAX_SEEDS", "MAX_SEED", "SPLITS", "FAMILIES",
           "WORLDS", "DEFAULT_WORLD", "CATEGORY_ID"]
