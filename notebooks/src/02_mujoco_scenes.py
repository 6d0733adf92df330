# %% [markdown]
# # 02 · MuJoCo scenes: procedural homes, views and the action model
#
# The paper trains its photographer in Gibson scans and tests it on Gibson and Replica.
# We cannot download scans, so every home here is **generated from a seed** with MuJoCo:
# the `apartments` family stands in for Gibson, the differently styled `lofts` family for
# Replica (cross-dataset tests only).
#
# **What you will learn:**
#
# 1. how a scene is generated from a seed, and that it is reproducible;
# 2. the two families side by side;
# 3. what the renderer returns: RGB, depth and segmentation;
# 4. the pose lattice and the nine actions of the paper (Sec. 4);
# 5. what a collision does;
# 6. a random walk in meshcat (inline, and saved as a standalone HTML);
# 7. how fast rendering is.
#
# Set `AUTOPHOTO_QUICK=1` for a fast run (what `make test` does).
#
# | symbol | meaning |
# |:---|:---|
# | $(x, y, \theta)$ | a pose: position on the floor in metres and heading in degrees (a `Pose`) |
# | $h$ | the camera's height above the floor |
# | $W \times H$ | an image's width and height in pixels |
# | $\mathrm{fov}_x$, $\mathrm{fov}_y$ | the horizontal and vertical fields of view |
# | RGB, depth, segmentation | the colour image, the metric distance along the optical axis, and the object and category of each pixel |

# %%
import os

import matplotlib.pyplot as plt
import numpy as np

import autophoto
from autophoto.constants import ACTION_NAMES, CAMERA_HEIGHT_M, CAMERA_HFOV_DEG
from autophoto.viz import figures
from autophoto.world import SPLITS, make_scene
from autophoto.world.navigation import Navigator, Pose
from autophoto.world.render import Renderer

QUICK = os.environ.get("AUTOPHOTO_QUICK") == "1"
SIZE = 128 if QUICK else 224  # the paper rendered 224x224
print(f"autophoto {autophoto.__version__}, quick mode: {QUICK}")

# %% [markdown]
# ## 1. A scene from a seed
#
# `make_scene(family, seed)` draws a floor plan (a rectangle split recursively into 2-5
# rooms, joined by doorways along a random spanning tree), a style (palette, procedural
# numpy textures), furniture groups placed against walls, and a lighting mood. The scene
# is plain data written as MJCF text: the same seed gives byte-identical MJCF on every
# machine, and `scene.hash` is a content hash of that text plus the texture recipes.
#
# Why seeds rather than scans: the question the paper asks is whether the photographer
# generalises to homes it never saw (Sec. 7.3), so what matters is a clean separation of
# training and test homes, and as many of them as training needs. A seed is a home that anyone
# can rebuild exactly, so a split is a list of integers, and a result can be traced to the very
# scenes it was measured on (the hash goes into every view-bank and cache key).

# %%
scene = make_scene("apartments", 3)
print(scene)
print("hash again:", make_scene("apartments", 3).hash, "| another seed:", make_scene("apartments", 4).hash)
for room in scene.rooms:
    print(f"  {room.name:15s} {room.size[0]:.2f} x {room.size[1]:.2f} m")
print("\n".join(scene.mjcf.splitlines()[:12]))

# %% [markdown]
# Every geom belongs to an *object* with a semantic category; the metadata keeps room
# names and object boxes. Named splits fix which seeds train and which test:

# %%
from collections import Counter

print({k: (fam, f"{seeds[0]}-{seeds[-1]}", len(seeds)) for k, (fam, seeds) in SPLITS.items()})
Counter(o.category for o in scene.objects).most_common()

# %%
nav = Navigator(scene)
fig, ax = plt.subplots(figsize=(7, 6))
figures.topdown_map(scene, nav, ax=ax, legend=True)
plt.show()

# %% [markdown]
# ## 2. The two families side by side
# Apartments: closed rooms, doorways, warm/modern/colourful palettes and dark or urban ones
# (charcoal and teal walls, concrete, painted brick, black steel), moods from *daylight* through
# *evening, mixed, overcast, dusk* to *night*, a dimmer on every light, and sparse furnishing a
# quarter of the time. Lofts: one open space with alcoves, tall ceilings with beams, big
# steel-framed windows, concrete or pale Scandinavian wood, moods *overcast, golden hour,
# night*. Each row shows the most furnished of twelve random views and the map.

# %%
fig = figures.scene_gallery([make_scene("apartments", 7), make_scene("lofts", 2003)], n_views=4,
                            size=SIZE, progress=False)
plt.show()

# %% [markdown]
# ## 3. RGB, depth and segmentation
# The camera stands $h = 1.5$ m above the floor, level, with a $90^\circ$ horizontal field
# of view. For a $W \times H$ image the vertical field of view is
# $\mathrm{fov}_y = 2\arctan\left(\tan(45^\circ)\,H/W\right)$. Depth is metric distance
# along the optical axis; segmentation gives the object id and category of each pixel.
# The learned aesthetic model will only ever see the RGB; depth and segmentation are
# *privileged* inputs of the simulated rater (notebook 01).
#
# The camera is level at 1.5 m because that is the robot's camera: the paper mounted a webcam
# 1.5 m above the ground on its Jackal "to approximately match the camera angle that would be
# typically used by human photographers" (Sec. 7.4). Training at the height and field of view
# of deployment avoids a gap between the views the policy learnt on and the ones it will see.

# %%
print(f"camera height {CAMERA_HEIGHT_M} m, horizontal fov {CAMERA_HFOV_DEG} deg")
renderer = Renderer(scene, SIZE, SIZE)
pose = Pose(*scene.rooms[0].center, 30)
if not nav.is_navigable(pose.x, pose.y):
    pose = nav.sample_pose(np.random.default_rng(0))
view = renderer.render(pose)
print(view.rgb.shape, view.rgb.dtype, view.depth.dtype, f"depth {view.depth.min():.2f}-{view.depth.max():.2f} m")
figures.view_panels(view, title=f"{scene.name} at {pose}")
plt.show()

# %% [markdown]
# Exposure: a gain multiplies the linear pixel values and clips, as a camera set to the
# wrong exposure would. The aesthetics training later uses $\times 4$ and $\times 0.5$.

# %%
figures.filmstrip([renderer.render_rgb(pose, exposure=g) for g in (0.5, 1.0, 4.0)],
                  ["exposure x0.5", "x1", "x4"], tile=2.5)
plt.show()

# %% [markdown]
# ## 4. The pose lattice and the nine actions
# Positions snap to a 5 cm grid and headings to $10^\circ$, so a pose always gives the same
# view: later notebooks cache features by `pose.key`. The actions keep the indices of
# the authors' code:

# %%
from IPython.display import Markdown, display

display(Markdown("| index | action |\n|---:|:---|\n" + "\n".join(f"| {i} | `{name}` |" for i, name in enumerate(ACTION_NAMES))))
print(Pose(1.234, 2.0, 14), Pose(0, 0, -10))

# %%
start = nav.sample_pose(np.random.default_rng(3))
results = [nav.move(start, a) for a in range(9)]
figures.filmstrip([renderer.render_rgb(start)] + [renderer.render_rgb(p) for p, _ in results],
                  ["start"] + [f"{a} {ACTION_NAMES[a]}" + (" (blocked)" if hit else "")
                               for a, (p, hit) in enumerate(results)], ncols=5, tile=2.0)
plt.show()

# %% [markdown]
# ## 5. Collisions
# The agent is a disc of radius 0.2 m. The occupancy grid (5 cm cells) holds the walls
# and furniture footprints, inflated by the radius; a move whose straight path leaves
# the navigable area is refused: the agent stays where it is and `collided=True`
# (the authors' simulator also stopped at obstacles; no penalty). No penalty is needed: a
# refused move leaves the view unchanged, so it earns no score difference and still pays the
# time penalty (notebook 03), and the recurrent policy can notice that the view did not change
# and choose another action (as on the authors' robot, Sec. 7.4). Walk forward until
# something is in the way:

# %%
p, path, hit = start, [start], False
while not hit and len(path) < 60:
    p, hit = nav.move(p, 0)
    path.append(p)
print(f"{len(path) - 1} forward actions, the last one collided: {hit}; final pose {p}")
fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
figures.topdown_map(scene, nav, path=path, ax=axes[0], title="walking forward until blocked")
axes[1].imshow(renderer.render_rgb(p))
axes[1].set_title("the view where the agent stopped")
axes[1].axis("off")
plt.show()

# %% [markdown]
# ## 6. A random walk in meshcat
# `autophoto.viz` draws the scene (ceilings hidden) and the trajectory: the path, a
# camera frustum per pose, the last view as a billboard, and an animation that replays
# the walk (press *play* in the viewer's Animations panel). The meshcat server binds to
# localhost and is stopped when the `with` block ends; `save_html` writes a
# self-contained file that works offline.

# %%
from autophoto.viz import meshcat_viz as mv
from autophoto.viz.scene3d import random_walk, show_episode

walk_scene = make_scene("lofts", 2003)
walk_nav = Navigator(walk_scene)
rng = np.random.default_rng(0)
poses, actions, hits = random_walk(walk_nav, walk_nav.sample_pose(rng), 12 if QUICK else 40, rng)
with Renderer(walk_scene, 128, 128) as r:
    views = [r.render_rgb(q) for q in poses]
os.makedirs("out", exist_ok=True)
with mv.open_visualizer() as session:
    show_episode(session.vis, walk_scene, poses, views, fps=3)  # opens above the path
    html_path = mv.save_html(session.vis, "out/02_random_walk.html")
    inline = session.vis.render_static(height=420)
print(f"{sum(hits)} of {len(actions)} actions collided; saved {html_path} ({html_path.stat().st_size / 1e6:.1f} MB)")
inline

# %% [markdown]
# ## 7. Rendering speed
# Why it matters: every step of training and evaluation renders at least one view (Greedy
# looks at eight per round), and the shipped agent trained for 400k steps (README), so the
# cost of a frame is multiplied by hundreds of thousands.
# The default MuJoCo shadow map (4096) and 4x multisampling cost tens of milliseconds
# per frame on a CPU. We turn shadows and multisampling off, draw planes on a coarse
# grid and coarse meshes for round shapes, and read RGB and depth from one pass. The
# benchmark (`autophoto bench render`) runs our renderer and MuJoCo's stock
# `mujoco.Renderer` at default quality in the same process:

# %%
from autophoto.bench import bench_render, format_render_table

rows = bench_render("apartments", 1, sizes=(128,) if QUICK else (128, 224), min_time=0.3 if QUICK else 2.0,
                    n_poses=20 if QUICK else 100)
display(Markdown(format_render_table(rows)))
renderer.close()

# %% [markdown]
# ## Exercises
#
# Each changes something a cell above computed. Think about the result before opening the answer:
# its code, run as a new cell at the end of the notebook (after running the notebook from the
# top), makes the change and prints what the answer discusses.

# %% [markdown]
# **Question 1.** From the `start` pose of the cell of the nine actions, move forward and then
# backward, and separately turn left by 30 degrees twelve times. When does *forward then
# backward* bring the camera back exactly, and why do later notebooks care?
#
# <details><summary>Answer</summary>
#
# ```python
# fwd, hit = nav.move(start, 0)
# back, _ = nav.move(fwd, 4)
# turned = start
# for _ in range(12):
#     turned, _ = nav.move(turned, 1)
# print(f"forward collided: {hit}, back at the start: {back == start}, turned back to the start: {turned == start}")
# ```
#
# Whenever the forward move was not refused (`hit` is `False`): the displacement is rounded to
# whole 5 cm cells in a way that makes forward and backward exact opposites, and twelve 30-degree
# turns are a full circle on the 10-degree heading lattice, so `turned == start` always. If the
# forward move collided, the camera did not move and the backward move is a genuine step back:
# `back != start` (try other seeds in `default_rng(3)` to find a start facing a wall). Exact
# returns matter three times later. Greedy and Key Frame (notebook 05) undo moves and must land
# on the view they left; the view cache keyed by `pose.key` hits on a return; and a loop that
# comes back to its start earns exactly zero from the score-difference reward (notebook 03).
#
# </details>

# %% [markdown]
# **Question 2.** Render the view of the RGB cell with `Renderer(scene, 192, 108)` (a 16:9 frame)
# instead of `Renderer(scene, SIZE, SIZE)`. What is the vertical field of view now, and what does
# the camera see differently?
#
# <details><summary>Answer</summary>
#
# ```python
# fovy = np.degrees(2 * np.arctan(np.tan(np.radians(CAMERA_HFOV_DEG / 2)) * 108 / 192))
# print(f"vertical field of view at 192 x 108: {fovy:.1f} degrees")
# with Renderer(scene, 192, 108) as wide_renderer:
#     figures.filmstrip([wide_renderer.render_rgb(pose), view.rgb], ["192 x 108", f"{SIZE} x {SIZE}"], tile=2.5)
# plt.show()
# ```
#
# By the formula above, $\mathrm{fov}_y = 2\arctan(\tan 45^\circ \cdot 108/192) = 2\arctan(0.5625)
# \approx 58.7^\circ$. The horizontal field stays $90^\circ$, so the frame shows the same width
# of the room and less of the floor and ceiling. The aesthetic model takes square inputs
# (notebook 01 resizes every image to its input size), so a non-square frame would reach it
# squashed: one more reason the whole project renders square views.
#
# </details>

# %% [markdown]
# **Question 3.** Run the rendering benchmark of section 7 with `sizes=(64, 128, 224)`. Does the
# frame rate scale with the number of pixels?
#
# <details><summary>Answer</summary>
#
# ```python
# speed = bench_render("apartments", 1, sizes=(64, 128, 224), min_time=0.3 if QUICK else 2.0,
#                      n_poses=20 if QUICK else 100, baseline=False)
# display(Markdown(format_render_table(speed)))
# fps = {row["size"]: row["rgb_fps"] for row in speed}
# slowdown = fps[128] / fps[224]
# print(f"224 px has {(224 / 128) ** 2:.1f} times the pixels of 128 px and renders RGB {slowdown:.2f} times "
#       f"slower ({fps[128]:.0f} against {fps[224]:.0f} frames a second); 64 px is {fps[64] / fps[128]:.2f} "
#       f"times as fast as 128 px")
# ```
#
# No. A 224 px frame has about three times the pixels of a 128 px one, yet it renders far less
# than three times slower: the printed slowdown was about 1.3 on our 2-core CPU (it varies with
# the machine and its load; the cell prints this run's). Most of the cost of a frame does not
# grow with its size (the scene's several hundred geoms are processed for every frame), so going
# down to 64 px gains little, while going up to the paper's 224 px costs less than the pixel count
# suggests. What does change a lot is the quality setting: section 7's table runs MuJoCo's stock
# `mujoco.Renderer` at its default quality (a 4096 shadow map and 4x multisampling) beside ours,
# and its ratio column prints how many times slower that is.
#
# </details>
