"""Scene description primitives and the deterministic MJCF writer.

A scene is first described as plain data (geoms, materials, textures, lights, objects)
and then written as MJCF text. The text is byte-identical for the same description on
every machine: numbers are rounded and printed with a fixed format, and textures are
referenced by file name (their pixels are passed to MuJoCo as an in-memory asset
dictionary, and their *recipes*, not their pixels, enter the scene hash).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import InputError

# Semantic categories. The index is the category id stored in segmentation maps.
STRUCTURE_CATEGORIES = ("wall", "floor", "ceiling", "door_frame", "window")
FURNITURE_CATEGORIES = (
    "sofa",
    "armchair",
    "coffee_table",
    "dining_table",
    "chair",
    "bed",
    "nightstand",
    "bookshelf",
    "desk",
    "office_chair",
    "lamp",
    "plant",
    "rug",
    "wall_art",
    "tv",
    "tv_cabinet",
    "kitchen_counter",
    "wardrobe",
    "fridge",
    "side_table",
    "ceiling_light",
    "curtain",
    "bench",
    "stool",
    "sideboard",
    "decor",
    "kitchen_island",
    "shelving",
    "beam",
)
CATEGORIES = STRUCTURE_CATEGORIES + FURNITURE_CATEGORIES
CATEGORY_ID = {name: i for i, name in enumerate(CATEGORIES)}
# Things a photographer would call "subjects" (everything but the building itself).
SUBJECT_CATEGORIES = tuple(c for c in FURNITURE_CATEGORIES if c not in ("beam",))


def fmt(x: float) -> str:
    """Canonical text for a number: 4 decimals, trailing zeros stripped, no '-0'."""
    v = round(float(x), 4) + 0.0
    s = f"{v:.4f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def fmtv(v) -> str:
    return " ".join(fmt(x) for x in v)


def yaw_quat(yaw_deg: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of a rotation about +z; exact for multiples of 90."""
    k = round(yaw_deg / 90.0)
    if abs(yaw_deg - 90.0 * k) < 1e-9:
        h = math.sqrt(0.5)
        return ((1, 0, 0, 0), (h, 0, 0, h), (0, 0, 0, 1), (h, 0, 0, -h))[k % 4]
    a = math.radians(yaw_deg) / 2
    return (math.cos(a), 0.0, 0.0, math.sin(a))


def quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_to_mat(q):
    w, x, y, z = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


# A vertical plane: rotate the plane's normal (+z) onto a horizontal direction.
# Rx(-90) turns +z into +y; then yaw turns +y into the wanted normal.
_RX_M90 = (math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0)


def wall_plane_quat(normal_yaw_deg: float):
    """Orientation of a vertical plane whose visible side faces ``normal_yaw_deg``."""
    return quat_mul(yaw_quat(normal_yaw_deg - 90.0), _RX_M90)


DOWN_QUAT = (0.0, 1.0, 0.0, 0.0)  # plane facing -z (ceilings)


@dataclass
class TextureSpec:
    """A procedural texture of a scene description: a kind of :mod:`autophoto.world.textures` and its
    parameters, baked at ``size`` px."""
    name: str
    kind: str  # a kind of autophoto.world.textures
    params: dict
    size: int = 128
    mjtype: str = "2d"  # '2d' for planes, 'cube' for boxes and other solids


@dataclass
class MaterialSpec:
    """A MuJoCo material of a scene description: colour, optional texture and its repeat, emission and the
    specular terms."""
    name: str
    rgba: tuple = (1.0, 1.0, 1.0, 1.0)
    texture: str | None = None
    texrepeat: tuple = (1.0, 1.0)
    texuniform: bool = False
    emission: float = 0.0
    specular: float = 0.2
    shininess: float = 0.3
    reflectance: float = 0.0


@dataclass
class GeomSpec:
    """One geom of a scene description: a MuJoCo primitive with its size, pose and material, and the object
    id the segmentation reports (-1 for structure)."""
    type: str  # box | plane | cylinder | sphere | ellipsoid | capsule
    size: tuple
    pos: tuple
    quat: tuple = (1.0, 0.0, 0.0, 0.0)
    material: str | None = None
    object_id: int = -1
    rgba: tuple | None = None


@dataclass
class LightSpec:
    """One light of a scene description (point or directional) with MuJoCo's colour and attenuation terms."""
    pos: tuple
    dir: tuple = (0.0, 0.0, -1.0)
    directional: bool = False
    diffuse: tuple = (0.6, 0.6, 0.6)
    specular: tuple = (0.1, 0.1, 0.1)
    ambient: tuple = (0.0, 0.0, 0.0)
    attenuation: tuple = (1.0, 0.0, 0.0)


@dataclass
class ObjectInfo:
    """One semantic object: a piece of furniture, a wall piece, a floor..."""

    id: int
    category: str
    room: str  # the room (or loft zone) name it belongs to; '' for shared structure
    aabb: tuple = ()  # (xmin, ymin, zmin, xmax, ymax, zmax), filled by the builder
    footprint: tuple | None = None  # (x0, y0, x1, y1) obstacle for navigation, or None
    name: str = ""

    @property
    def category_id(self) -> int:
        return CATEGORY_ID[self.category]


def geom_aabb(g: GeomSpec) -> tuple:
    """Axis-aligned box (xmin, ymin, zmin, xmax, ymax, zmax) of a geom."""
    if g.type == "box":
        he = g.size
    elif g.type == "plane":
        he = (g.size[0], g.size[1], 0.0)
    elif g.type in ("sphere",):
        he = (g.size[0],) * 3
    elif g.type == "ellipsoid":
        he = g.size
    elif g.type == "cylinder":
        he = (g.size[0], g.size[0], g.size[1])
    elif g.type == "capsule":
        he = (g.size[0], g.size[0], g.size[1] + g.size[0])
    else:
        raise ValueError(f"unknown geom type {g.type!r}")
    m = quat_to_mat(g.quat)
    ext = [sum(abs(m[r][c]) * he[c] for c in range(3)) for r in range(3)]
    return tuple(g.pos[i] - ext[i] for i in range(3)) + tuple(g.pos[i] + ext[i] for i in range(3))


@dataclass
class SceneDescription:
    """Everything needed to write the MJCF of a scene."""

    textures: dict = field(default_factory=dict)  # name -> TextureSpec
    materials: dict = field(default_factory=dict)  # name -> MaterialSpec
    geoms: list = field(default_factory=list)  # GeomSpec, in MJCF (= geom id) order
    objects: list = field(default_factory=list)  # ObjectInfo, index = object id
    lights: list = field(default_factory=list)
    ambient: tuple = (0.25, 0.25, 0.25)
    extent: float = 20.0  # metres; near/far clip planes are fractions of it

    # -- building ------------------------------------------------------------------------
    def add_texture(self, spec: TextureSpec) -> str:
        if spec.name in self.textures:
            raise ValueError(f"duplicate texture name {spec.name!r}")
        self.textures[spec.name] = spec
        return spec.name

    def add_material(self, spec: MaterialSpec) -> str:
        if spec.name in self.materials:
            raise ValueError(f"duplicate material name {spec.name!r}")
        if spec.texture is not None and spec.texture not in self.textures:
            raise ValueError(f"material {spec.name!r} uses unknown texture {spec.texture!r}")
        self.materials[spec.name] = spec
        return spec.name

    def new_object(self, category: str, room: str, footprint=None, name: str = "") -> int:
        if category not in CATEGORY_ID:
            raise InputError(f"unknown category {category!r}; known: {', '.join(CATEGORIES)}")
        oid = len(self.objects)
        self.objects.append(ObjectInfo(oid, category, room, (), footprint, name or f"{category}_{oid}"))
        return oid

    def add_geom(self, object_id: int, type: str, size, pos, quat=(1.0, 0.0, 0.0, 0.0), material=None, rgba=None):
        if material is not None and material not in self.materials:
            raise ValueError(f"geom uses unknown material {material!r}")
        if not 0 <= object_id < len(self.objects):
            raise ValueError(f"geom refers to unknown object id {object_id}")
        g = GeomSpec(type, tuple(size), tuple(pos), tuple(quat), material, object_id, rgba)
        self.geoms.append(g)
        return g

    def finalize(self) -> None:
        """Compute every object's AABB from its geoms."""
        boxes: dict[int, list] = {}
        for g in self.geoms:
            boxes.setdefault(g.object_id, []).append(geom_aabb(g))
        for o in self.objects:
            bs = boxes.get(o.id)
            if not bs:
                raise ValueError(f"object {o.name} has no geoms")
            o.aabb = tuple(round(min(b[i] for b in bs), 4) for i in range(3)) + tuple(
                round(max(b[i] for b in bs), 4) for i in range(3, 6)
            )

    # -- writing -------------------------------------------------------------------------
    def to_mjcf(self, model_name: str) -> str:
        out = [f'<mujoco model="{model_name}">']
        out.append('  <compiler angle="degree"/>')
        out.append("  <visual>")
        # Quality chosen by measurement (MEASURED.md): no shadow map, no multisampling,
        # coarse curved-geom meshes. Offscreen buffer large enough for 640x480 renders.
        out.append('    <global fovy="90" offwidth="640" offheight="640"/>')
        out.append('    <quality shadowsize="0" offsamples="0" numslices="10" numstacks="5" numquads="1"/>')
        out.append(
            f'    <headlight ambient="{fmtv(self.ambient)}" diffuse="0 0 0" specular="0 0 0" active="1"/>'
        )
        # MuJoCo's clip planes are relative to the model extent: near 2 cm, far = extent.
        out.append(f'    <map znear="{fmt(0.02 / self.extent)}" zfar="1"/>')
        out.append("  </visual>")
        out.append(f'  <statistic extent="{fmt(self.extent)}" center="0 0 1"/>')
        out.append("  <asset>")
        for t in self.textures.values():
            out.append(f'    <texture name="{t.name}" type="{t.mjtype}" file="{t.name}.png"/>')
        for m in self.materials.values():
            attrs = [f'name="{m.name}"', f'rgba="{fmtv(m.rgba)}"']
            if m.texture:
                attrs.append(f'texture="{m.texture}"')
                attrs.append(f'texrepeat="{fmtv(m.texrepeat)}"')
                if m.texuniform:
                    attrs.append('texuniform="true"')
            attrs.append(f'emission="{fmt(m.emission)}"')
            attrs.append(f'specular="{fmt(m.specular)}"')
            attrs.append(f'shininess="{fmt(m.shininess)}"')
            attrs.append(f'reflectance="{fmt(m.reflectance)}"')
            out.append("    <material " + " ".join(attrs) + "/>")
        out.append("  </asset>")
        out.append("  <worldbody>")
        for i, li in enumerate(self.lights):
            out.append(
                f'    <light name="light{i}" pos="{fmtv(li.pos)}" dir="{fmtv(li.dir)}" '
                f'directional="{"true" if li.directional else "false"}" castshadow="false" '
                f'diffuse="{fmtv(li.diffuse)}" specular="{fmtv(li.specular)}" ambient="{fmtv(li.ambient)}" '
                f'attenuation="{fmtv(li.attenuation)}"/>'
            )
        for gid, g in enumerate(self.geoms):
            o = self.objects[g.object_id]
            attrs = [
                f'name="g{gid}_o{o.id}_{o.category}"',
                f'type="{g.type}"',
                f'size="{fmtv(g.size)}"',
                f'pos="{fmtv(g.pos)}"',
            ]
            if tuple(g.quat) != (1.0, 0.0, 0.0, 0.0) and tuple(g.quat) != (1, 0, 0, 0):
                attrs.append(f'quat="{fmtv(g.quat)}"')
            if g.material:
                attrs.append(f'material="{g.material}"')
            if g.rgba is not None:
                attrs.append(f'rgba="{fmtv(g.rgba)}"')
            attrs.append('contype="0" conaffinity="0"')
            out.append("    <geom " + " ".join(attrs) + "/>")
        out.append("  </worldbody>")
        out.append("</mujoco>")
        return "\n".join(out) + "\n"
