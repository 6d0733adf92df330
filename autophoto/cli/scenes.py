"""``autophoto scenes gallery | show | info`` and ``autophoto tour``: the world's scenes."""

import dataclasses
import json
from pathlib import Path
from typing import ClassVar, Literal

from ._base import Command, Family, ImageSide, Int, Seed, Seeds, seeds

MAX_WALK_STEPS = 10_000


@dataclasses.dataclass(frozen=True)
class Gallery(Command):
    """a grid of random views per scene plus its top-down map (PNG)"""

    family: Family = "apartments"
    seeds: Seeds = "0-7"
    """the scenes' seeds, e.g. 0-7 or 1,3,5"""
    out: str = "gallery.png"
    views: Int(1, 64) = 4
    """views per scene"""
    size: ImageSide = 160
    """view side in pixels"""
    view_seed: Seed = 0
    pick: Literal["furnished", "random"] = "furnished"
    """furnished: the most furnished non-close-up views of 3x as many random poses; random: the first draws"""

    OUTPUTS: ClassVar[dict] = {"out": "image"}

    def run(self) -> int:
        from ..viz.figures import save_figure, scene_gallery
        from ..world.scenes import make_scene

        scenes = [make_scene(self.family, s) for s in seeds(self.seeds)]
        fig = scene_gallery(scenes, n_views=self.views, size=self.size, seed=self.view_seed, pick=self.pick)
        print(f"gallery: {save_figure(fig, self.out).resolve()}")
        return 0


@dataclasses.dataclass(frozen=True)
class Show(Command):
    """a standalone meshcat HTML of a scene with a random walk"""

    family: Family = "lofts"
    seed: Seed = 2003
    html: str = "scene.html"
    """the HTML file to write"""
    steps: Int(0, MAX_WALK_STEPS) = 40
    """steps of the random walk"""
    walk_seed: Seed = 0
    textures: bool = False
    """upload textures (much larger HTML)"""

    OUTPUTS: ClassVar[dict] = {"html": "file"}

    def run(self) -> int:
        from ..viz.scene3d import scene_html
        from ..world.scenes import make_scene

        scene = make_scene(self.family, self.seed)
        out, poses, _ = scene_html(scene, self.html, walk_steps=self.steps, seed=self.walk_seed, textures=self.textures)
        print(f"{scene}\nmeshcat HTML ({len(poses) - 1}-step random walk): {Path(out).resolve()}")
        return 0


@dataclasses.dataclass(frozen=True)
class Info(Command):
    """rooms, furniture and navigable area of a scene"""

    family: Family = "apartments"
    seed: Seed = 0
    json: bool = False
    """print the full metadata as JSON"""

    def run(self) -> int:
        from ..world.navigation import Navigator
        from ..world.scenes import make_scene

        scene = make_scene(self.family, self.seed)
        if self.json:
            print(json.dumps(scene.metadata(), indent=1))
            return 0
        nav = Navigator(scene)
        print(scene)
        print(f"bounds {scene.bounds} m, wall height {scene.height} m, navigable {nav.navigable_area:.1f} m2")
        for r in scene.rooms:
            objs = [o.category for o in scene.objects if o.room == r.name and o.category not in
                    ("wall", "floor", "ceiling", "window")]
            print(f"  {r.name:16s} {r.size[0]:.2f} x {r.size[1]:.2f} m  navigable "
                  f"{nav.room_navigable_area(r.name):5.1f} m2  {', '.join(sorted(set(objs)))}")
        return 0


@dataclasses.dataclass(frozen=True)
class Tour(Command):
    """a scene's random tour: filmstrip, map, gallery and a meshcat HTML"""

    out: str = "out/tour"
    family: Family = "apartments"
    seed: Seed = 3
    steps: Int(1, MAX_WALK_STEPS) = 23
    """steps of the random walk"""

    OUTPUTS: ClassVar[dict] = {"out": "dir"}

    def run(self) -> int:
        from ..viz.scene3d import tour

        res = tour(self.family, self.seed, self.out, steps=self.steps)
        print(res["scene"])
        for label, p in res["files"].items():
            print(f"{label:15s} {Path(p).resolve()}")
        return 0
