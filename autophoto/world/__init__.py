"""The simulated world: procedural MuJoCo homes, rendering and navigation."""

from .geometry import CATEGORIES, CATEGORY_ID, STRUCTURE_CATEGORIES, SUBJECT_CATEGORIES
from .scenes import FAMILIES, SPLITS, Scene, make_scene, parse_seeds, split_seeds

__all__ = [
    "CATEGORIES",
    "CATEGORY_ID",
    "STRUCTURE_CATEGORIES",
    "SUBJECT_CATEGORIES",
    "FAMILIES",
    "SPLITS",
    "Scene",
    "make_scene",
    "parse_seeds",
    "split_seeds",
]
