"""Matplotlib figures: top-down maps with poses and paths, filmstrips, scene galleries."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._io import atomic_write
from ..errors import InputError
from ..world.geometry import CATEGORIES

# Colours for the top-down map, per category (others fall back to grey).
CATEGORY_COLORS = {
    "sofa": "#c0504d", "armchair": "#d07c5a", "coffee_table": "#8c6d46", "dining_table": "#8c6d46",
    "chair": "#b08d57", "bed": "#4f81bd", "nightstand": "#7f6a4f", "bookshelf": "#6b4f2f", "desk": "#8064a2",
    "office_chair": "#5f5f5f", "lamp": "#f2c14e", "plant": "#4caf50", "rug": "#e6b8a2", "wall_art": "#9b59b6",
    "tv": "#222222", "tv_cabinet": "#5a4632", "kitchen_counter": "#95a5a6", "wardrobe": "#7b5e3b",
    "fridge": "#bdc3c7", "side_table": "#a0785a", "ceiling_light": "#ffe082", "curtain": "#5c7caa",
    "bench": "#8d6e63", "stool": "#6d4c41", "sideboard": "#795548", "decor": "#e67e22",
    "kitchen_island": "#7f8c8d", "shelving": "#444444",
}


def pyplot():
    """matplotlib.pyplot, on the Agg backend when there is no display (imported on first use)."""
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline") and \
            "DISPLAY" not in os.environ:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _pose_xyz(p):
    if hasattr(p, "yaw_deg"):
        return float(p.x), float(p.y), float(p.yaw_deg)
    x, y, yaw = p
    return float(x), float(y), float(yaw)


def topdown_map(scene, navigator=None, poses: Sequence | None = None, path: Sequence | None = None, ax=None,
                show_navigable: bool = True, labels: bool = True, cone_len: float = 0.6, fov_deg: float = 90.0,
                title: str | None = None, legend: bool = False):
    """Draw a scene from above: rooms, walls, furniture by category, navigable area.

    ``poses`` get view cones (``fov_deg`` wide); ``path`` (a pose sequence) is drawn as a
    polyline with its start (circle) and end (star). Returns the matplotlib axes.
    """
    plt = pyplot()
    from matplotlib.patches import Polygon, Rectangle

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    for r in scene.rooms:
        x0, y0, x1, y1 = r.line_rect
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="#f4f1ea", edgecolor="none", zorder=0))
    if show_navigable and navigator is not None:
        xmin, xmax, ymin, ymax = navigator.extent()
        nav = np.ma.masked_where(~navigator.navigable, np.ones(navigator.navigable.shape))
        ax.imshow(nav, origin="lower", extent=(xmin, xmax, ymin, ymax), cmap="Greens", vmin=0, vmax=3,
                  alpha=0.55, zorder=1, interpolation="nearest")
    seen = {}
    order = sorted(scene.objects, key=lambda o: (o.category != "rug", o.aabb[5] if o.aabb else 0))
    for o in order:
        if o.category in ("floor", "ceiling", "window", "wall_art", "ceiling_light", "beam", "door_frame"):
            continue
        x0, y0, _, x1, y1, _ = o.aabb
        if o.category == "wall":
            continue
        color = CATEGORY_COLORS.get(o.category, "#999999")
        alpha = 0.45 if o.footprint is None else 0.9
        patch = Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor=color, edgecolor="#333333", linewidth=0.3,
                          alpha=alpha, zorder=2 if o.category == "rug" else 3)
        ax.add_patch(patch)
        seen.setdefault(o.category, patch)
    for g in scene.desc.geoms:
        o = scene.objects[g.object_id]
        if o.category == "wall" and g.type == "box" and g.size[2] > 0.3 and g.pos[2] - g.size[2] < 0.5:
            ax.add_patch(Rectangle((g.pos[0] - g.size[0], g.pos[1] - g.size[1]), 2 * g.size[0], 2 * g.size[1],
                                   facecolor="#2b2b2b", edgecolor="none", zorder=4))
    for w in scene.plan.windows:
        if w.axis == "x":
            ax.plot([w.a, w.b], [w.coord, w.coord], color="#5dade2", linewidth=3, zorder=5, solid_capstyle="butt")
        else:
            ax.plot([w.coord, w.coord], [w.a, w.b], color="#5dade2", linewidth=3, zorder=5, solid_capstyle="butt")
    if labels:
        for r in scene.rooms:
            cx, cy = r.center
            ax.text(cx, cy, r.name, ha="center", va="center", fontsize=8, color="#222222", zorder=8,
                    bbox=dict(boxstyle="round,pad=0.2", facecolor="white", alpha=0.7, edgecolor="none"))
    for p in poses or ():
        x, y, yaw = _pose_xyz(p)
        a0, a1 = math.radians(yaw - fov_deg / 2), math.radians(yaw + fov_deg / 2)
        tri = [(x, y), (x + cone_len * math.cos(a0), y + cone_len * math.sin(a0)),
               (x + cone_len * math.cos(a1), y + cone_len * math.sin(a1))]
        ax.add_patch(Polygon(tri, closed=True, facecolor="#ff3366", alpha=0.35, edgecolor="#ff3366", zorder=6))
        ax.plot([x], [y], "o", color="#ff3366", markersize=3, zorder=7)
    if path:
        xy = np.array([_pose_xyz(p)[:2] for p in path])
        ax.plot(xy[:, 0], xy[:, 1], "-", color="#1f4e79", linewidth=1.5, zorder=7)
        ax.plot(xy[0, 0], xy[0, 1], "o", color="#1f4e79", markersize=7, zorder=8)
        ax.plot(xy[-1, 0], xy[-1, 1], "*", color="#e74c3c", markersize=12, zorder=8)
        for p in (path[0], path[-1]):
            x, y, yaw = _pose_xyz(p)
            ax.arrow(x, y, 0.4 * math.cos(math.radians(yaw)), 0.4 * math.sin(math.radians(yaw)), width=0.02,
                     color="#1f4e79", zorder=8, length_includes_head=True)
    x0, y0, x1, y1 = scene.bounds
    ax.set_xlim(x0 - 0.3, x1 + 0.3)
    ax.set_ylim(y0 - 0.3, y1 + 0.3)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title if title is not None else f"{scene.name} ({scene.mood}, {scene.palette})", fontsize=9)
    if legend and seen:
        ax.legend(list(seen.values()), list(seen.keys()), fontsize=6, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return ax


def filmstrip(views: Sequence, captions: Sequence[str] | None = None, ncols: int | None = None,
              tile: float = 1.8, title: str | None = None):
    """A grid of views (RGB arrays or Views) with captions; returns the figure."""
    plt = pyplot()
    imgs = [v.rgb if hasattr(v, "rgb") else np.asarray(v) for v in views]
    if not imgs:
        raise InputError("filmstrip needs at least one view")
    for i, im in enumerate(imgs):
        if im.ndim != 3 or im.shape[2] != 3:
            raise InputError(f"view {i} has shape {im.shape}; expected (H, W, 3) RGB")
    n = len(imgs)
    ncols = ncols or min(n, 8)
    nrows = int(math.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(tile * ncols, tile * nrows + (0.4 if title else 0)),
                             squeeze=False)
    for k, ax in enumerate(axes.ravel()):
        ax.axis("off")
        if k < n:
            ax.imshow(imgs[k])
            if captions is not None and k < len(captions):
                ax.set_title(captions[k], fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def furnished_share(view) -> float:
    """Share of a view's pixels that show furniture or decor (not walls, floors, ceilings)."""
    from ..world.geometry import CATEGORY_ID, SUBJECT_CATEGORIES

    ids = np.array([CATEGORY_ID[c] for c in SUBJECT_CATEGORIES])
    return float(np.isin(view.category_id, ids).mean())


def _showcase_score(view) -> float:
    """Furniture in view, but not a close-up: furnished share times the share of pixels
    farther than 1.2 m."""
    return furnished_share(view) * float((view.depth > 1.2).mean())


def scene_gallery(scenes: Sequence, n_views: int = 4, size: int = 160, seed: int = 0, progress: bool = True,
                  pick: str = "furnished", candidates: int = 3):
    """One row per scene: ``n_views`` views at random navigable poses and the top-down map.

    ``pick='random'`` shows the first random poses drawn; ``pick='furnished'`` draws
    ``candidates * n_views`` random poses and shows the ones with the most furniture in
    view that are not close-ups (what a visitor would look at rather than a bare wall).
    """
    if pick not in ("random", "furnished"):
        raise InputError(f"pick must be 'random' or 'furnished', got {pick!r}")
    plt = pyplot()
    from .._progress import tqdm
    from ..world.navigation import Navigator
    from ..world.render import Renderer

    fig, axes = plt.subplots(len(scenes), n_views + 1, figsize=(2.2 * (n_views + 1), 2.3 * len(scenes)),
                             squeeze=False)
    for row, scene in enumerate(tqdm(scenes, desc="gallery", disable=not progress)):
        nav = Navigator(scene)
        rng = np.random.default_rng([seed, scene.seed])
        with Renderer(scene, size, size) as r:
            if pick == "random":
                poses = [nav.sample_pose(rng) for _ in range(n_views)]
                imgs = [r.render_rgb(p) for p in poses]
            else:
                cands = [nav.sample_pose(rng) for _ in range(n_views * candidates)]
                views = [r.render(p) for p in cands]
                best = sorted(range(len(cands)), key=lambda i: -_showcase_score(views[i]))[:n_views]
                poses = [cands[i] for i in best]
                imgs = [views[i].rgb for i in best]
            for k, p in enumerate(poses):
                ax = axes[row, k]
                ax.imshow(imgs[k])
                ax.axis("off")
                ax.set_title(f"({p.x:.2f}, {p.y:.2f}, {p.yaw_deg}°)", fontsize=6)
        topdown_map(scene, nav, poses=poses, ax=axes[row, n_views], labels=True, cone_len=0.8)
        axes[row, 0].text(-0.05, 0.5, scene.name, transform=axes[row, 0].transAxes, rotation=90, ha="right",
                          va="center", fontsize=8)
    fig.tight_layout()
    return fig


def save_figure(fig, path, dpi: int = 110) -> Path:
    """Save atomically (temp file, then rename); returns the path."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or None  # a file object has no name to infer it from
    return atomic_write(path, lambda f: fig.savefig(f, format=fmt, dpi=dpi, bbox_inches="tight"))


def category_legend() -> dict:
    return {c: CATEGORY_COLORS.get(c, "#999999") for c in CATEGORIES}


def view_panels(view, scene=None, title: str | None = None):
    """RGB, depth (metres) and category segmentation of one View side by side."""
    plt = pyplot()
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    if view.depth is None or view.category_id is None:
        raise InputError("view_panels needs a View rendered with depth=True and segmentation=True")
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.8))
    axes[0].imshow(view.rgb)
    axes[0].set_title("RGB")
    im = axes[1].imshow(view.depth, cmap="magma_r")
    axes[1].set_title("depth (m)")
    fig.colorbar(im, ax=axes[1], fraction=0.046, pad=0.04)
    present = sorted(int(c) for c in np.unique(view.category_id) if c >= 0)
    palette = ["#2b2b2b"] + [_category_color(CATEGORIES[c]) for c in present]
    lut = np.zeros(len(CATEGORIES) + 1, dtype=int)
    for k, c in enumerate(present):
        lut[c + 1] = k + 1
    axes[2].imshow(lut[view.category_id + 1], cmap=ListedColormap(palette), vmin=0, vmax=len(palette) - 1,
                   interpolation="nearest")
    axes[2].set_title("segmentation (category)")
    axes[2].legend(handles=[Patch(color=_category_color(CATEGORIES[c]), label=CATEGORIES[c]) for c in present],
                   fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


_STRUCTURE_COLORS = {"wall": "#d9d4c7", "floor": "#a0785a", "ceiling": "#f5f5f5", "door_frame": "#7f7f7f",
                     "window": "#5dade2", "beam": "#4a4a4a"}


def _category_color(cat: str) -> str:
    return CATEGORY_COLORS.get(cat) or _STRUCTURE_COLORS.get(cat, "#999999")


def crops_figure(image, boxes, scores, k: int = 3, ax=None, title: str | None = None):
    """A wide image with its ``k`` best (green) and ``k`` worst (red) crops outlined."""
    plt = pyplot()
    from matplotlib.patches import Rectangle

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.5))
    ax.imshow(image)
    order = np.argsort(np.asarray(scores))
    for idx, color in ((order[::-1][:k], "#2ecc71"), (order[:k], "#e74c3c")):
        for i in idx:
            x1, y1, x2, y2 = boxes[i]
            ax.add_patch(Rectangle((x1, y1), x2 - x1, y2 - y1, fill=False, edgecolor=color, linewidth=1.8))
            ax.text(x1 + 2, y1 + 8, f"{scores[i]:.2f}", color=color, fontsize=7, weight="bold")
    ax.axis("off")
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def terms_chart(terms: Sequence[dict], labels: Sequence[str], ax=None, title: str | None = None):
    """Grouped horizontal bars of rater terms (one group per term, one bar per view)."""
    plt = pyplot()
    names = list(terms[0])
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 0.35 * len(names) + 1))
    h = 0.8 / len(terms)
    y = np.arange(len(names))
    for k, (t, lab) in enumerate(zip(terms, labels)):
        ax.barh(y + k * h, [t[n] for n in names], height=h, label=lab)
    ax.set_yticks(y + 0.4 - h / 2)
    ax.set_yticklabels(names, fontsize=8)
    ax.set_xlim(0, 1)
    ax.invert_yaxis()
    ax.legend(fontsize=7)
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def learning_curves(log: Sequence[dict], keys=("loss", "rank", "sim", "expo"), ax=None, title: str | None = None,
                    smooth: int = 5):
    """Loss components against iterations from a training log (list of dicts)."""
    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.5))
    it = np.array([r["iteration"] for r in log])
    for k in keys:
        if not log or k not in log[0]:
            continue
        v = np.array([r[k] for r in log], dtype=float)
        if smooth > 1 and len(v) > smooth:
            v = np.convolve(v, np.ones(smooth) / smooth, mode="valid")
            ax.plot(it[smooth - 1:], v, label=k)
        else:
            ax.plot(it, v, label=k)
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss")
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def bank_map(scene, bank, navigator=None, start=None, region=None, ax=None, title: str | None = None):
    """A view bank on the top-down map: each sample a dot coloured by its score; optional
    start pose and its local region (indices) circled."""
    plt = pyplot()
    ax = topdown_map(scene, navigator, ax=ax, show_navigable=False, labels=True, title=title or "")
    sc = ax.scatter(bank.poses[:, 0], bank.poses[:, 1], c=bank.scores, s=6, cmap="viridis", zorder=9)
    plt.colorbar(sc, ax=ax, fraction=0.046, pad=0.02, label="score")
    if region is not None:
        ax.scatter(bank.poses[region, 0], bank.poses[region, 1], s=14, facecolors="none", edgecolors="#e74c3c",
                   linewidths=0.7, zorder=10)
    if start is not None:
        x, y, _ = _pose_xyz(start)
        ax.plot([x], [y], marker="*", color="#e74c3c", markersize=14, zorder=11)
    return ax
