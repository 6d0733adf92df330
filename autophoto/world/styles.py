"""Looks: palettes, materials (with procedural textures) and lighting moods.

A *style* maps the material roles used by :mod:`autophoto.world.furniture` (``wood``,
``fabric``, ``glow``...) to concrete materials of one scene. Apartments and lofts use
different palettes and materials, so the two families look different (our stand-ins for
Gibson and Replica differ in style as those datasets do).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import textures as tx
from .geometry import LightSpec, MaterialSpec, SceneDescription, TextureSpec


def _c(hexstr: str) -> tuple:
    h = hexstr.lstrip("#")
    return tuple(round(int(h[i : i + 2], 16) / 255.0, 4) for i in (0, 2, 4))


PALETTES = {
    "apartments": {
        "warm": dict(
            walls=["#e9dfcf", "#dfe3d3", "#efe6da", "#d9c9b4", "#e4d6c8"],
            wood=["#a0703f", "#b5834e", "#8a5a34"],
            fabric=["#b5563a", "#c9a046", "#6d7b4a", "#8c6a5a", "#a34f4f"],
            accent=["#2f5d62", "#d4a373", "#e9c46a", "#7f5539"],
            floor_wood=["#9b6b3e", "#b08150", "#7d5232"],
            tiles=["#e8e4dc", "#c9b8a3", "#b9c4c2"],
        ),
        "modern": dict(
            walls=["#e6e7e8", "#d5d8dc", "#f1f0ec", "#c9ced3", "#dcd9d3"],
            wood=["#5a3d2b", "#6b4a33", "#4a3326"],
            fabric=["#3d4451", "#2f4858", "#56606b", "#7a8a99", "#284b63"],
            accent=["#e07a5f", "#f2cc8f", "#81b29a", "#f4f1de"],
            floor_wood=["#6e4b33", "#83603f", "#5b4030"],
            tiles=["#f0f0f0", "#9aa0a6", "#d8d4cc"],
        ),
        "colourful": dict(
            walls=["#cfe3ea", "#f1d6d0", "#d7ecd9", "#f3e6c4", "#ddd5ec"],
            wood=["#c49a6c", "#d2b48c", "#b58a5a"],
            fabric=["#e76f51", "#2a9d8f", "#f4a261", "#457b9d", "#e9c46a"],
            accent=["#264653", "#f28482", "#84a59d", "#f6bd60"],
            floor_wood=["#c08f5e", "#b9875a", "#a8784c"],
            tiles=["#ffffff", "#a8dadc", "#f1faee"],
        ),
    },
    "lofts": {
        "industrial": dict(
            walls=["#b9b5ae", "#a8a49d", "#c4bfb6"],
            wood=["#5c3a24", "#6b4428", "#4e3120"],
            fabric=["#8b4a2b", "#3f4a3c", "#2e3a46", "#7a5c3e"],
            accent=["#c0803a", "#9c2f2f", "#d9b26f"],
            floor_wood=["#4a3223", "#5a3c28"],
            tiles=["#3a3a3a", "#6d6d6d"],
        ),
        "scandi": dict(
            walls=["#f4f2ee", "#eeebe5", "#f7f6f2"],
            wood=["#d8b98f", "#e0c49c", "#cfae82"],
            fabric=["#c9c3b8", "#a9b4a3", "#8fa3b0", "#d8cfc4"],
            accent=["#7d9a85", "#c88f6b", "#5f7d95"],
            floor_wood=["#d6b88e", "#e2c8a0", "#ccab80"],
            tiles=["#ffffff", "#dcdcdc"],
        ),
    },
}


#: World 2: apartments get two more palettes, from bright to dark: ``dark`` (deep
#: painted walls, dark woods) and ``urban`` (concrete and painted-brick walls, black steel, concrete
#: floors). Lofts keep theirs; what stays lofts-only is their open plan, beams and steel windows.
PALETTES_W2 = {
    "apartments": {
        "dark": dict(
            walls=["#3b4148", "#2f3e46", "#4a3f3a", "#39433a", "#514a5c"],
            wood=["#3e2a1e", "#4a3121", "#2f2119"],
            fabric=["#6b4e3d", "#3f4f5a", "#7a3b3b", "#55603f", "#2b2b30"],
            accent=["#c9a227", "#b5651d", "#8fa3a3", "#d9cbb0"],
            floor_wood=["#3a281c", "#47301f", "#2e2018"],
            tiles=["#2b2b2b", "#5b5f63", "#3c4a4f"],
        ),
        "urban": dict(
            walls=["#9e9d99", "#b3afa8", "#8a8d90", "#c2beb6", "#a7a39b"],
            wood=["#5c3a24", "#4e3120", "#6b4a33"],
            fabric=["#5a5a5a", "#7b4b2a", "#34495e", "#8c7b6b", "#2e3b33"],
            accent=["#d35400", "#c0a062", "#7f8c8d", "#a93226"],
            floor_wood=["#5b4030", "#6e4b33", "#4a3223"],
            tiles=["#4d4d4d", "#8a8a8a", "#2f2f2f"],
        ),
    },
}


@dataclass(frozen=True)
class Mood:
    """A lighting mood: ambient fill, sun, ceiling lights, lamp glow and window emission, with their colours
    (see :data:`MOODS`)."""
    name: str
    ambient: float  # headlight ambient (a uniform fill, no direction)
    sun: float  # directional light intensity
    sun_color: tuple
    room_light: float  # ceiling point lights
    room_color: tuple
    glow: float  # emission of lamp shades
    window: float  # emission of window panes (the view outside)
    window_tint: tuple


MOODS = {
    "apartments": {
        "daylight": Mood("daylight", 0.5, 0.45, (1.0, 0.98, 0.93), 0.12, (1.0, 0.95, 0.85), 0.35, 1.0, (1, 1, 1)),
        "evening": Mood("evening", 0.26, 0.0, (1, 1, 1), 0.75, (1.0, 0.82, 0.6), 1.0, 0.55, (0.45, 0.5, 0.75)),
        "mixed": Mood("mixed", 0.33, 0.3, (1.0, 0.93, 0.82), 0.4, (1.0, 0.88, 0.7), 0.8, 0.85, (1.0, 0.88, 0.78)),
    },
    "lofts": {
        "overcast": Mood("overcast", 0.5, 0.35, (0.92, 0.96, 1.0), 0.1, (1.0, 1.0, 1.0), 0.3, 1.0, (0.95, 0.97, 1)),
        "golden_hour": Mood("golden_hour", 0.3, 0.6, (1.0, 0.8, 0.55), 0.2, (1.0, 0.85, 0.65), 0.6, 1.0, (1.0, 0.85, 0.65)),
        "night": Mood("night", 0.24, 0.0, (1, 1, 1), 0.7, (1.0, 0.8, 0.55), 1.0, 0.35, (0.3, 0.35, 0.6)),
    },
}


#: World 2's extra apartment moods: from daylight to night (numbers of their own, not the lofts').
MOODS_W2 = {
    "apartments": {
        "overcast": Mood("overcast", 0.42, 0.22, (0.9, 0.94, 1.0), 0.12, (1.0, 1.0, 1.0), 0.3, 0.8, (0.9, 0.93, 1.0)),
        "dusk": Mood("dusk", 0.22, 0.12, (1.0, 0.7, 0.5), 0.45, (1.0, 0.82, 0.62), 0.9, 0.45, (0.6, 0.5, 0.65)),
        "night": Mood("night", 0.17, 0.0, (1, 1, 1), 0.55, (1.0, 0.78, 0.52), 1.0, 0.2, (0.2, 0.24, 0.45)),
    },
}

#: World 2: every apartment's lights are scaled by a dimmer drawn uniformly from this range.
DIMMER_W2 = (0.7, 1.1)


def palettes(family: str, world: int = 1) -> dict:
    """The palettes of ``family`` in ``world`` (1: the original homes; 2: with :data:`PALETTES_W2`)."""
    return {**PALETTES[family], **(PALETTES_W2.get(family, {}) if world >= 2 else {})}


def moods(family: str, world: int = 1) -> dict:
    """The lighting moods of ``family`` in ``world`` (2 adds :data:`MOODS_W2`)."""
    return {**MOODS[family], **(MOODS_W2.get(family, {}) if world >= 2 else {})}


def dimmed(mood: Mood, k: float) -> Mood:
    """``mood`` with its ambient, sun and ceiling lights scaled by ``k``."""
    import dataclasses

    return dataclasses.replace(mood, ambient=round(mood.ambient * k, 4), sun=round(mood.sun * k, 4),
                               room_light=round(mood.room_light * k, 4))


class Style:
    """Creates the textures and materials of one scene and resolves material roles."""

    def __init__(self, desc: SceneDescription, family: str, rng: np.random.Generator, mood: Mood, world: int = 1):
        self.desc, self.family, self.rng, self.mood = desc, family, rng, mood
        # world 2's extra looks apply to apartments only; world 1 draws exactly as it always did
        self.varied = world >= 2 and family == "apartments"
        pals = palettes(family, world)
        names = sorted(pals)
        self.palette_name = names[int(rng.integers(0, len(names)))]
        self.pal = pals[self.palette_name]
        self.roles: dict[str, str] = {}
        self._n = 0
        self._build_common()

    # -- helpers -------------------------------------------------------------------------
    def pick(self, key: str) -> tuple:
        lst = self.pal[key]
        return _c(lst[int(self.rng.integers(0, len(lst)))])

    def texture(self, kind: str, palette=None, size=128, mjtype="2d") -> str:
        params = tx.sample_texture_params(kind, self.rng, palette)
        name = f"tex{len(self.desc.textures)}_{kind}"
        self.desc.add_texture(TextureSpec(name, kind, params, size, mjtype))
        return name

    def material(self, rgba=(1, 1, 1, 1), texture=None, repeat=(1, 1), uniform=False, emission=0.0,
                 specular=0.15, shininess=0.2, prefix="mat") -> str:
        name = f"{prefix}{len(self.desc.materials)}"
        rgba = tuple(rgba) if len(rgba) == 4 else tuple(rgba) + (1.0,)
        return self.desc.add_material(
            MaterialSpec(name, rgba, texture, tuple(repeat), uniform, emission, specular, shininess)
        )

    def _tex_mat(self, role, kind, base, accent=None, mjtype="cube", specular=0.15, shininess=0.2, **extra):
        pal = {"base": list(base)}
        if accent is not None:
            pal["accent"] = list(accent)
        t = self.texture(kind, {**pal, **extra}, mjtype=mjtype)
        self.roles[role] = self.material(texture=t, specular=specular, shininess=shininess)

    def _plain(self, role, rgb, emission=0.0, specular=0.15, shininess=0.2):
        self.roles[role] = self.material(tuple(rgb) + (1.0,), emission=emission, specular=specular,
                                         shininess=shininess)

    # -- the shared set of roles ---------------------------------------------------------
    def _build_common(self) -> None:
        m = self.mood
        wood = self.pick("wood")
        self._tex_mat("wood", "wood", wood, specular=0.25, shininess=0.4)
        dark = tuple(round(v * 0.55, 4) for v in wood)
        self._plain("wood_dark", dark)
        self._tex_mat("wood_light", "wood", tuple(min(1.0, v * 1.25) for v in wood) if self.family == "lofts"
                      else (0.93, 0.92, 0.9), specular=0.2)
        fabric = self.pick("fabric")
        self._tex_mat("fabric", "fabric", fabric)
        self._tex_mat("cushion", "fabric", tuple(min(1.0, v * 1.08) for v in fabric))
        self._tex_mat("fabric_accent", "fabric", self.pick("accent"))
        self._plain("fabric_dark", (0.16, 0.17, 0.19))
        metal = (0.1, 0.1, 0.11) if self.family == "lofts" or self._urban else (0.72, 0.72, 0.74)
        self._plain("metal", metal, specular=0.6, shininess=0.7)
        self._plain("metal_dark", (0.12, 0.12, 0.13), specular=0.5, shininess=0.6)
        self._plain("black", (0.05, 0.05, 0.06), specular=0.4, shininess=0.6)
        self._plain("white", (0.93, 0.93, 0.92))
        self._plain("screen", (0.04, 0.06, 0.1), emission=0.15 if m.room_light > 0.5 else 0.05, specular=0.8,
                    shininess=0.9)
        self._tex_mat("books", "books", self.pick("accent"), self.pick("fabric"))
        self._plain("ceramic", (0.92, 0.9, 0.86), specular=0.5, shininess=0.6)
        self._plain("ceramic_accent", self.pick("accent"), specular=0.5, shininess=0.6)
        self._plain("appliance", (0.88, 0.89, 0.9) if self.rng.random() < 0.6 else (0.62, 0.63, 0.65),
                    specular=0.6, shininess=0.7)
        cab = self.pick("tiles") if self.family == "apartments" else self.pick("wood")
        self._tex_mat("cabinet", "wood", cab, planks=False) if self.family == "lofts" else self._plain("cabinet", cab)
        self._plain("cabinet_dark", tuple(round(v * 0.7, 4) for v in cab))
        self._tex_mat("marble", "marble", (0.92, 0.91, 0.89) if self.rng.random() < 0.7 else (0.2, 0.2, 0.22),
                      specular=0.6, shininess=0.8)
        self._tex_mat("tiles_splash", "tiles", self.pick("tiles"))
        self._tex_mat("white_fabric", "fabric", (0.95, 0.95, 0.94))
        self._tex_mat("bedding", "fabric", self.pick("fabric"))
        self._tex_mat("headboard", "fabric", self.pick("accent")) if self.rng.random() < 0.5 else self._tex_mat(
            "headboard", "wood", wood, planks=False)
        self._tex_mat("pillow", "fabric", (0.96, 0.95, 0.92))
        self._plain("glow", (1.0, 0.92, 0.75), emission=m.glow)
        self._plain("pot", (0.72, 0.4, 0.26) if self.rng.random() < 0.5 else (0.9, 0.9, 0.88), specular=0.3)
        self._plain("soil", (0.2, 0.14, 0.1))
        self._plain("leaf", (0.18, 0.42, 0.17))
        self._plain("leaf2", (0.26, 0.52, 0.22))
        self._plain("flower", self.pick("accent"))
        self._plain("fruit", (0.85, 0.45, 0.12))
        self._plain("frame", (0.08, 0.08, 0.08) if self.rng.random() < 0.5 else (0.78, 0.65, 0.38))
        self._tex_mat("curtain", "fabric", self.pick("fabric") if self.family == "apartments" else (0.9, 0.89, 0.86))
        self._plain("ceiling", (0.96, 0.96, 0.95), emission=0.3)  # stands in for light bounced off the walls
        self._plain("wall_core", (0.85, 0.84, 0.82))
        self._plain("door_frame", (0.95, 0.95, 0.93) if self.family == "apartments" else (0.1, 0.1, 0.1))
        self._plain("window_frame", (0.95, 0.95, 0.95) if self.family == "apartments" else (0.08, 0.08, 0.09),
                    specular=0.3)
        self._plain("skirting", (0.95, 0.95, 0.93) if self.family == "apartments" else (0.3, 0.3, 0.3))
        sky = self.texture("sky", None, size=128)
        self.roles["window"] = self.material(tuple(m.window_tint) + (1.0,), texture=sky, emission=m.window)
        if self.family == "lofts":
            self._plain("beam", self.pick("wood") if self.palette_name == "scandi" else (0.12, 0.12, 0.13))

    @property
    def _urban(self) -> bool:
        return self.varied and self.palette_name == "urban"

    # -- per-object materials ------------------------------------------------------------
    def rug(self) -> str:
        t = self.texture("carpet", {"base": list(self.pick("fabric")), "accent": list(self.pick("accent"))},
                         mjtype="cube")
        return self.material(texture=t, specular=0.05)

    def art(self) -> str:
        cols = [list(self.pick(k)) for k in ("accent", "fabric", "accent", "walls")]
        t = self.texture("painting", {"base": cols[0], "accent": cols[1], "colors": cols}, size=128)
        return self.material(texture=t, specular=0.05)

    def wall(self, room_kind: str) -> str:
        base = self.pick("walls")
        if self.varied:
            return self._wall_varied(room_kind, base)
        if self.family == "lofts":
            kind = "concrete" if self.palette_name == "industrial" else "plaster"
        else:
            kind = "wallpaper" if (room_kind in ("bedroom", "living", "hallway") and self.rng.random() < 0.45) \
                else "plaster"
        t = self.texture(kind, {"base": list(base), "accent": list(self.pick("accent"))}, size=128)
        # a little emission stands in for light bounced between walls (no global illumination here)
        return self.material(texture=t, repeat=(0.6, 0.6), uniform=True, specular=0.05, emission=0.25)

    def _wall_varied(self, room_kind: str, base) -> str:
        """World 2's apartment walls: concrete and brick in urban homes, deep paint in dark ones."""
        u = self.rng.random()
        if self.palette_name == "urban":
            kind = "concrete" if u < 0.4 else ("brick" if u < 0.75 else "plaster")
        elif self.palette_name == "dark":
            kind = "brick" if u < 0.2 else ("wallpaper" if u < 0.4 and room_kind != "kitchen" else "plaster")
        else:
            kind = "brick" if u < 0.1 and room_kind in ("living", "kitchen") else (
                "wallpaper" if u < 0.45 and room_kind in ("bedroom", "living", "hallway") else "plaster")
        pal = {"accent": list(self.pick("accent"))}
        if kind == "brick":
            if self.palette_name == "dark":  # painted over in the room's deep colour
                pal = {"base": list(base), "accent": [round(v * 0.8, 4) for v in base]}
        else:
            pal["base"] = list(base)
        t = self.texture(kind, pal, size=128)
        return self.material(texture=t, repeat=(0.6, 0.6), uniform=True, specular=0.05, emission=0.25)

    def floor(self, room_kind: str) -> str:
        if room_kind in ("kitchen", "kitchen_zone"):
            t = self.texture("tiles", {"base": list(self.pick("tiles"))}, size=128)
            return self.material(texture=t, repeat=(0.8, 0.8), uniform=True, specular=0.3, shininess=0.5)
        if (self.family == "lofts" and self.palette_name == "industrial") or (
                self._urban and room_kind not in ("bedroom",) and self.rng.random() < 0.6):
            t = self.texture("concrete", {"base": [0.55, 0.54, 0.52]}, size=128)
            return self.material(texture=t, repeat=(0.3, 0.3), uniform=True, specular=0.35, shininess=0.5)
        if room_kind == "bedroom" and self.rng.random() < 0.35:
            t = self.texture("carpet", {"base": list(self.pick("walls"))}, size=128)
            return self.material(texture=t, repeat=(0.7, 0.7), uniform=True, specular=0.02)
        t = self.texture("wood", {"base": list(self.pick("floor_wood")), "planks": True}, size=128)
        return self.material(texture=t, repeat=(0.45, 0.45), uniform=True, specular=0.3, shininess=0.45)

    def resolve(self, role: str) -> str:
        try:
            return self.roles[role]
        except KeyError:
            raise KeyError(f"style has no material for role {role!r}") from None


def add_lights(desc: SceneDescription, mood: Mood, rooms, height: float, rng) -> None:
    """At most 8 lights (the OpenGL fixed pipeline limit): a sun and ceiling lights."""
    desc.ambient = (mood.ambient, mood.ambient, mood.ambient)
    if mood.sun > 0:
        az = float(rng.uniform(0, 2 * np.pi))
        d = (round(np.cos(az) * 0.85, 3), round(np.sin(az) * 0.85, 3), -0.5)  # low sun: walls get light
        desc.lights.append(
            LightSpec(pos=(0.0, 0.0, 10.0), dir=d, directional=True,
                      diffuse=tuple(round(mood.sun * c, 4) for c in mood.sun_color), specular=(0.1, 0.1, 0.1))
        )
    budget = 8 - len(desc.lights)
    for room in sorted(rooms, key=lambda r: -r.area)[:budget]:
        cx, cy = room.center
        k = mood.room_light * (1.0 + 0.15 * min(room.area, 30) / 30)
        desc.lights.append(
            LightSpec(pos=(round(cx, 2), round(cy, 2), round(height - 0.35, 2)), dir=(0, 0, -1), directional=False,
                      diffuse=tuple(round(k * c, 4) for c in mood.room_color), specular=(0.05, 0.05, 0.05),
                      attenuation=(0.4, 0.12, 0.04))
        )
