"""``autophoto data ava-like | cpc-like``: synthetic AVA-like and CPC-like sets, rated by the
simulated panel."""

import dataclasses
from pathlib import Path
from typing import ClassVar

from ._base import Command, Float, Int, Seed


@dataclasses.dataclass(frozen=True)
class _Set(Command):
    out: str
    n: Int(1, 10**7)
    """number of images"""
    split: str = "apartments/train"
    """scene split; held-out sets: apartments/test"""
    seed: Seed = 0
    max_scenes: Int(1, none=True) = None
    """use only this many scenes of the split"""
    overwrite: bool = False
    """replace an existing, different set at --out"""
    quiet: bool = False
    """no progress bar"""

    OUTPUTS: ClassVar[dict] = {"out": "dir"}

    def make(self, fn, **kw) -> int:
        res = fn(self.out, self.n, self.split, self.seed, max_scenes=self.max_scenes, overwrite=self.overwrite,
                 progress=not self.quiet, **kw)
        if res["skipped"]:
            print(f"{Path(res['out']).resolve()}: already complete (same arguments); nothing to do")
        else:
            rate = res.get("views_per_s", res.get("images_per_s"))
            print(f"{Path(res['out']).resolve()}: {res['n']} images in {res['seconds']:.1f} s ({rate:.1f}/s)")
        return 0


@dataclasses.dataclass(frozen=True)
class AvaLike(_Set):
    """rendered views with AVA-style vote counts (AVA.txt, tags.txt, images/)"""

    size: Int(16, 1024) = 128
    """square image side (px)"""

    def run(self) -> int:
        from ..aesthetics.datagen import make_ava_like

        return self.make(make_ava_like, size=self.size)


@dataclasses.dataclass(frozen=True)
class CpcLike(_Set):
    """wide views with 24 scored crops each (images/, CollectedAnnotationsRaw/)"""

    width: Int(32, 2048) = 192
    height: Int(32, 2048) = 144
    hfov: Float(30, 150) = 115.0
    """horizontal field of view of the wide render (degrees)"""
    crops: Int(2, 1000) = 24
    annotators: Int(1, 1000) = 6

    def run(self) -> int:
        from ..aesthetics.datagen import make_cpc_like

        return self.make(make_cpc_like, size=(self.width, self.height), hfov_deg=self.hfov, n_crops=self.crops,
                         n_annotators=self.annotators)
