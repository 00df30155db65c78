"""The draw-down rig: the geometry of the two boxes, the outlet plates, the flap and the fill,
as a described, checked object (the issue "The draw-down rig as labs build it").

Coordinates: x = width, y = depth, z = up; z = 0 is the lower box's floor, the boxes are
centred on x = 0 and y = 0. From the bottom up:

- the lower box, ``lower.width × lower.depth``, walls from z = 0 to ``lower.height``, open at
  the top;
- a gap of ``lower.drop`` (0: the plates close the lower box, so the heap growing in it reaches
  the outlet and ends the flow, as in the seed paper);
- the outlet plates, ``outlet.plate_thickness`` thick, spanning the whole footprint of both
  boxes, with a slot over the upper box's full depth: ``outlet.width`` wide at the top, centred
  at ``outlet.offset``, its edges bevelled ``outlet.bevel_deg`` from vertical so it widens
  downwards (bottom width ``outlet.bottom_width``);
- the flap under the plates closing the slot: ``slide`` (moves out along +y at ``flap.speed``),
  ``trapdoor`` (two leaves hinged on axes along x at y = ±``flap.hinge``, meeting on the centre
  line, each swinging down by ``flap.angle_deg`` in ``flap.time``) or ``instant`` (drops away at
  20 m/s, clear of the bed within a step or two);
- the upper box, ``upper.width × upper.depth``, from the plates' top up ``upper.height``, filled
  with ``fill`` (a particle count, a mass or a fill height; rain-filled).

Presets (:meth:`Rig.preset`):

- ``seed``: SPEC §8's stated assumptions (the seed gives only the depths and the outlet): both
  boxes 1.0 m wide, lower 0.16 m deep and 0.18 m tall, upper 0.10 m deep and 0.62 m tall, a
  110 mm slot in a thin floor, a flap sliding out at 0.5 m/s, 32 370 pellets.
- ``magdeburg``: the open LIGGGHTS model of the Otto von Guericke University rig (the test the
  seed follows): upper box 500 × 100 × 500 mm; plates 20 mm thick with a centred 100 mm slot
  bevelled 20° (114.6 mm underneath); a two-leaf trapdoor hinged at y = ±107 mm, 90° in 0.2 s;
  its lower compartment 580 × 180 mm and 780 mm tall with its top 180 mm below the plates, so
  the heap never reaches the slot; filled to the count that fits (14 600 of the seed's pellets
  at a packing of 0.58).
- ``magdeburg-closed``: the same upper box, plates and trapdoor over a lower box that the plates
  close (drop 0) with the seed's lower depth (160 mm), 1.2 m wide and 0.20 m tall, so the heap's
  apex reaching the outlet ends the test as in the seed paper.
- ``seed-filled``: the Magdeburg proportions (a square upper box, the Magdeburg plates and
  trapdoor) scaled so the seed's 32 370 pellets fill it: upper box 0.745 × 0.10 × 0.745 m over
  the seed's closed lower box, widened to 1.2 m.

Any wall can come from an STL file instead (``stl: [{role, path, scale, offset}]``, roles
``upper``, ``lower``, ``plate``, ``flap`` for a sliding or instant flap, ``flap_front`` and
``flap_back`` for the trapdoor's leaves); the file replaces the generated wall of that role and a
flap from a file moves as the flap spec says.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from demcal.errors import parameter_error as _error

__all__ = ["Rig", "UpperBox", "LowerBox", "Outlet", "Flap", "Fill", "StlWall", "PRESETS", "PACKING"]

#: The packing fraction used to say how many particles a box holds (rain-filled pellets settle
#: near 0.58-0.60).
PACKING = 0.58

FLAP_KINDS = ("slide", "trapdoor", "instant")
ROLES = ("upper", "lower", "plate", "flap", "flap_front", "flap_back")


@dataclass(frozen=True)
class UpperBox:
    """The box that is filled: width (x), depth (y) and height (z) inside, m."""

    width: float = 1.0
    depth: float = 0.10
    height: float = 0.62


@dataclass(frozen=True)
class LowerBox:
    """The box the material falls into, m; ``drop`` is the gap between its top and the plates."""

    width: float = 1.0
    depth: float = 0.16
    height: float = 0.18
    drop: float = 0.0


@dataclass(frozen=True)
class Outlet:
    """The slot in the upper box's floor, over its full depth: top width and centre offset (m),
    plate thickness (m) and the bevel of its edges from vertical (degrees, widening downwards)."""

    width: float = 0.11
    offset: float = 0.0
    plate_thickness: float = 0.0
    bevel_deg: float = 0.0

    @property
    def bottom_width(self) -> float:
        """The slot's width at the plates' underside, m."""
        return self.width + 2.0 * self.plate_thickness * math.tan(math.radians(self.bevel_deg))


@dataclass(frozen=True)
class Flap:
    """How the outlet opens: ``slide`` at ``speed`` (m/s) along +y; ``trapdoor``, two leaves
    hinged at y = ±``hinge`` (m; default: 7 mm outside the upper box) swinging down by
    ``angle_deg`` in ``time`` (s); ``instant``, dropped away."""

    kind: str = "slide"
    speed: float = 0.5
    angle_deg: float = 90.0
    time: float = 0.2
    hinge: float | None = None


@dataclass(frozen=True)
class Fill:
    """How much goes into the upper box: exactly one of a particle count, a mass (kg) or a fill
    height (m, at a packing of 0.58). None of them: the count that fits."""

    count: int | None = None
    mass: float | None = None
    height: float | None = None


@dataclass(frozen=True)
class StlWall:
    """A wall from an STL file playing one role of the rig (replacing the generated one)."""

    role: str
    path: str
    scale: float = 1.0
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


_PARTS: dict[str, type] = {"upper": UpperBox, "lower": LowerBox, "outlet": Outlet, "flap": Flap, "fill": Fill}


@dataclass(frozen=True)
class Rig:
    """The draw-down rig (see the module's doc). Build one with :meth:`preset` or
    :meth:`from_dict`; :meth:`check` refuses a bad one naming the key."""

    name: str = "custom"
    upper: UpperBox = field(default_factory=UpperBox)
    lower: LowerBox = field(default_factory=LowerBox)
    outlet: Outlet = field(default_factory=Outlet)
    flap: Flap = field(default_factory=Flap)
    fill: Fill = field(default_factory=Fill)
    stl: tuple[StlWall, ...] = ()

    # ---- building -------------------------------------------------------------------------
    @staticmethod
    def preset(name: str) -> Rig:
        """One of :data:`PRESETS` (``seed``, ``magdeburg``, ``magdeburg-closed``, ``seed-filled``)."""
        if name not in PRESETS:
            raise _error("rig", name, f"unknown rig preset; valid: {', '.join(PRESETS)}")
        return PRESETS[name]

    @staticmethod
    def from_dict(d: Mapping[str, Any] | str | Rig | None, where: str = "rig") -> Rig:
        """A rig from a preset name, a mapping (``preset:`` and any parts overriding it, e.g.
        ``{preset: magdeburg, fill: {count: 8000}}``), a YAML file's path, or a rig; checked."""
        if d is None:
            return Rig.preset("seed")
        if isinstance(d, Rig):
            return d.check(where)
        if isinstance(d, (str, Path)):
            text = str(d)
            if text.endswith((".yaml", ".yml")):
                return Rig.from_yaml(text, where)
            return Rig.preset(text).check(where)
        if not isinstance(d, Mapping):
            raise _error(where, repr(d), "must be a preset name, a mapping or a YAML file")
        d = dict(d)
        base = Rig.preset(str(d.pop("preset"))) if "preset" in d else Rig()
        changes: dict[str, Any] = {}
        if "name" in d:
            changes["name"] = str(d.pop("name"))
        elif base.name != "custom":
            changes["name"] = base.name + ("" if not d else "+changes")
        for part, cls in _PARTS.items():
            if part not in d:
                continue
            given = d.pop(part)
            if not isinstance(given, Mapping):
                raise _error(f"{where}.{part}", repr(given), "must be a mapping of its keys")
            valid = {f.name for f in fields(cls)}
            for k in given:
                if k not in valid:
                    raise _error(f"{where}.{part}.{k}", given[k], f"unknown key; valid: {', '.join(sorted(valid))}")
            current = getattr(base, part)
            if part == "fill" and given:
                current = Fill()  # a fill given replaces the preset's (one of count, mass, height)
            changes[part] = replace(current, **{k: _number(f"{where}.{part}.{k}", v) for k, v in given.items()})
        if "stl" in d:
            walls = d.pop("stl")
            if not isinstance(walls, (list, tuple)):
                raise _error(f"{where}.stl", repr(walls), "must be a list of {role, path, scale, offset}")
            out = []
            for i, w in enumerate(walls):
                key = f"{where}.stl[{i}]"
                if not isinstance(w, Mapping) or "role" not in w or "path" not in w:
                    raise _error(key, repr(w), "must be a mapping with role and path (scale, offset optional)")
                extra = set(w) - {"role", "path", "scale", "offset"}
                if extra:
                    raise _error(f"{key}.{sorted(extra)[0]}", w[sorted(extra)[0]], "unknown key; valid: offset, path, role, scale")
                out.append(StlWall(str(w["role"]), str(w["path"]), float(w.get("scale", 1.0)), tuple(float(x) for x in w.get("offset", (0, 0, 0)))))  # type: ignore[arg-type]
            changes["stl"] = tuple(out)
        if d:
            k = sorted(d)[0]
            raise _error(f"{where}.{k}", d[k], f"unknown key; valid: preset, name, {', '.join(_PARTS)}, stl")
        return replace(base, **changes).check(where)

    @staticmethod
    def from_yaml(path: str | Path, where: str = "rig") -> Rig:
        """A rig from a YAML file holding the mapping of :meth:`from_dict` (or ``rig:`` and it)."""
        import yaml

        try:
            data = yaml.safe_load(Path(path).read_text())
        except (OSError, yaml.YAMLError) as e:
            raise _error(where, str(path), f"cannot read the rig file: {e}") from e
        if isinstance(data, Mapping) and set(data) == {"rig"}:
            data = data["rig"]
        rig = Rig.from_dict(data, where)
        base = Path(path).parent
        walls = tuple(replace(w, path=str(base / w.path)) if not Path(w.path).is_absolute() else w for w in rig.stl)
        return replace(rig, stl=walls)

    def to_dict(self) -> dict[str, Any]:
        """The rig as plain data (for criteria.json and configs); :meth:`from_dict` reads it back."""
        out = asdict(self)
        out["stl"] = [asdict(w) for w in self.stl]
        return out

    def scaled(self, scale: float) -> Rig:
        """The rig with its widths and heights (and the drop) times ``scale``, the fill count
        times scale² (depths, the outlet, the plates and the particles unchanged): the quick
        scenes' shrink."""
        if scale == 1.0:
            return self
        u, lo = self.upper, self.lower
        fill = self.fill
        if fill.count is not None:
            fill = replace(fill, count=int(round(fill.count * scale**2)))
        elif fill.mass is not None:
            fill = replace(fill, mass=fill.mass * scale**2)
        elif fill.height is not None:
            fill = replace(fill, height=fill.height * scale)
        return replace(self, name=f"{self.name}x{scale:g}", upper=replace(u, width=u.width * scale, height=u.height * scale),
                       lower=replace(lo, width=lo.width * scale, height=lo.height * scale, drop=lo.drop * scale), fill=fill)

    # ---- derived geometry -----------------------------------------------------------------
    @property
    def plate_bottom(self) -> float:
        """z of the plates' underside (where the flap sits), m."""
        return self.lower.height + self.lower.drop

    @property
    def plate_top(self) -> float:
        """z of the upper box's floor, m."""
        return self.plate_bottom + self.outlet.plate_thickness

    @property
    def top(self) -> float:
        """z of the upper box's rim, m."""
        return self.plate_top + self.upper.height

    @property
    def hinge(self) -> float:
        """The trapdoor leaves' hinge distance from the centre line, m."""
        return self.upper.depth / 2 + 0.007 if self.flap.hinge is None else float(self.flap.hinge)

    @property
    def closes_lower_box(self) -> bool:
        """Whether the plates close the lower box (the heap can reach the outlet and stop the flow)."""
        return self.lower.drop == 0.0

    def capacity(self, mean_volume: float) -> int:
        """How many particles of mean volume ``mean_volume`` the upper box holds at :data:`PACKING`."""
        return int(PACKING * self.upper.width * self.upper.depth * self.upper.height / mean_volume)

    def particle_count(self, mean_volume: float, mean_mass: float) -> int:
        """The fill as a particle count, for particles of that mean volume (m³) and mass (kg)."""
        f = self.fill
        if f.count is not None:
            return int(f.count)
        if f.mass is not None:
            return int(round(f.mass / mean_mass))
        if f.height is not None:
            return int(PACKING * self.upper.width * self.upper.depth * f.height / mean_volume)
        return self.capacity(mean_volume)

    # ---- checking -------------------------------------------------------------------------
    def check(self, where: str = "rig") -> Rig:
        """Refuses a rig that cannot be built, naming the key; returns the rig."""
        for part in ("upper", "lower", "outlet", "flap"):
            obj = getattr(self, part)
            for f in fields(obj):
                v = getattr(obj, f.name)
                if f.name in ("kind", "hinge") or v is None:
                    continue
                if not (isinstance(v, (int, float)) and math.isfinite(v)):
                    raise _error(f"{where}.{part}.{f.name}", v, "must be a finite number")
                zero_ok = f.name in ("drop", "offset", "plate_thickness", "bevel_deg")
                if (v < 0 or (v == 0 and not zero_ok)) and f.name != "offset":
                    raise _error(f"{where}.{part}.{f.name}", v, "must be >= 0" if zero_ok else "must be > 0")
        u, lo, o, fl = self.upper, self.lower, self.outlet, self.flap
        if o.bevel_deg >= 60.0:
            raise _error(f"{where}.outlet.bevel_deg", o.bevel_deg, "must be below 60 degrees (from vertical)")
        if o.plate_thickness >= u.height:
            raise _error(f"{where}.outlet.plate_thickness", o.plate_thickness, f"must be thinner than the upper box is tall ({u.height} m)")
        half = abs(o.offset) + max(o.width, o.bottom_width) / 2
        if half >= u.width / 2:
            raise _error(f"{where}.outlet.width", o.width, f"the slot (offset {o.offset} m, {o.bottom_width:.4g} m wide underneath) "
                         f"must lie inside the upper box ({u.width} m wide)")
        if half >= lo.width / 2:
            raise _error(f"{where}.outlet.width", o.width, f"the slot must lie above the lower box ({lo.width} m wide)")
        if lo.depth < u.depth:
            raise _error(f"{where}.lower.depth", lo.depth, f"must be at least the upper box's depth ({u.depth} m): the stream falls over the slot's full depth")
        if fl.kind not in FLAP_KINDS:
            raise _error(f"{where}.flap.kind", fl.kind, f"valid: {', '.join(FLAP_KINDS)}")
        if fl.kind == "trapdoor":
            if fl.hinge is not None and not (isinstance(fl.hinge, (int, float)) and math.isfinite(fl.hinge)):
                raise _error(f"{where}.flap.hinge", fl.hinge, "must be a finite number")
            if self.hinge < u.depth / 2:
                raise _error(f"{where}.flap.hinge", self.hinge, f"the leaves must reach the slot's ends: hinge >= half the upper depth ({u.depth / 2} m)")
            if not 0 < fl.angle_deg <= 180:
                raise _error(f"{where}.flap.angle_deg", fl.angle_deg, "must be in (0, 180]")
            # A swinging leaf must clear the lower box's floor.
            if self.hinge * math.sin(math.radians(min(fl.angle_deg, 90.0))) >= self.plate_bottom:
                raise _error(f"{where}.flap.hinge", self.hinge, f"a leaf this long swings through the lower box's floor ({self.plate_bottom} m below the plates)")
        given = [k for k in ("count", "mass", "height") if getattr(self.fill, k) is not None]
        if len(given) > 1:
            raise _error(f"{where}.fill.{given[1]}", getattr(self.fill, given[1]), f"give one of count, mass, height (also given: {given[0]})")
        for k in given:
            v = getattr(self.fill, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise _error(f"{where}.fill.{k}", v, "must be finite and > 0")
        if self.fill.height is not None and self.fill.height > u.height:
            raise _error(f"{where}.fill.height", self.fill.height, f"must not exceed the upper box's height ({u.height} m)")
        for i, w in enumerate(self.stl):
            if w.role not in ROLES:
                raise _error(f"{where}.stl[{i}].role", w.role, f"valid: {', '.join(ROLES)}")
            if (w.role in ("flap_front", "flap_back") and fl.kind != "trapdoor") or (w.role == "flap" and fl.kind == "trapdoor"):
                raise _error(f"{where}.stl[{i}].role", w.role, f"does not fit a {fl.kind} flap")
            if not Path(w.path).is_file():
                raise _error(f"{where}.stl[{i}].path", w.path, "no such file")
            if not (math.isfinite(w.scale) and w.scale > 0):
                raise _error(f"{where}.stl[{i}].scale", w.scale, "must be finite and > 0")
        roles = [w.role for w in self.stl]
        for r in set(roles):
            if roles.count(r) > 1:
                raise _error(f"{where}.stl", r, "each role may come from one file only")
        return self

    def check_fill(self, n_particles: int, mean_volume: float, where: str = "rig.fill") -> None:
        """Refuses a fill larger than the upper box holds at :data:`PACKING`."""
        cap = self.capacity(mean_volume)
        if n_particles > cap:
            raise _error(where, n_particles, f"more particles than fit: the upper box holds about {cap} at a packing of {PACKING}")
        if n_particles < 1:
            raise _error(where, n_particles, "must be >= 1")

    # ---- walls ----------------------------------------------------------------------------
    def surfaces(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The generated walls as triangle meshes (vertices, triangles) by name; the flap's
        closed position. Names: ``lower``, ``upper``, ``plate``, and ``flap`` or ``flap_front``
        and ``flap_back``."""
        u, lo, o = self.upper, self.lower, self.outlet
        zb, zt = self.plate_bottom, self.plate_top
        # The upper box's walls reach above its rim so the last rained-in batch cannot spill.
        rim = zt + 2.0 * u.height
        wl, dl, wu, du = lo.width / 2, lo.depth / 2, u.width / 2, u.depth / 2
        wp, dp = max(wl, wu), max(dl, du)  # the plates cover both boxes' footprints
        s_top0, s_top1 = o.offset - o.width / 2, o.offset + o.width / 2
        s_bot0, s_bot1 = o.offset - o.bottom_width / 2, o.offset + o.bottom_width / 2
        out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        out["lower"] = _mesh([_rect_z(-wl, wl, -dl, dl, 0.0), _rect_x(-wl, -dl, dl, 0.0, lo.height), _rect_x(wl, -dl, dl, 0.0, lo.height),
                              _rect_y(-dl, -wl, wl, 0.0, lo.height), _rect_y(dl, -wl, wl, 0.0, lo.height)])
        out["upper"] = _mesh([_rect_x(-wu, -du, du, zt, rim), _rect_x(wu, -du, du, zt, rim),
                              _rect_y(-du, -wu, wu, zb, rim), _rect_y(du, -wu, wu, zb, rim)])
        plate = [_rect_z(-wp, s_top0, -dp, dp, zt), _rect_z(s_top1, wp, -dp, dp, zt),
                 _rect_z(s_top0, s_top1, -dp, -du, zt), _rect_z(s_top0, s_top1, du, dp, zt)]
        if o.plate_thickness > 0:
            plate += [_rect_z(-wp, s_bot0, -dp, dp, zb), _rect_z(s_bot1, wp, -dp, dp, zb),
                      _rect_z(s_bot0, s_bot1, -dp, -du, zb), _rect_z(s_bot0, s_bot1, du, dp, zb),
                      _quad((s_top0, -du, zt), (s_top0, du, zt), (s_bot0, du, zb), (s_bot0, -du, zb)),
                      _quad((s_top1, -du, zt), (s_top1, du, zt), (s_bot1, du, zb), (s_bot1, -du, zb))]
        out["plate"] = _mesh(plate)
        # The flap overlaps the plates' underside by a largest pellet's radius at each edge.
        lap = 0.01
        if self.flap.kind == "trapdoor":
            h = self.hinge
            out["flap_front"] = _mesh([_rect_z(s_bot0 - lap, s_bot1 + lap, -h, 0.0, zb)])
            out["flap_back"] = _mesh([_rect_z(s_bot0 - lap, s_bot1 + lap, 0.0, h, zb)])
        else:
            out["flap"] = _mesh([_rect_z(s_bot0 - lap, s_bot1 + lap, -du, du, zb)])
        return out

    def flap_motions(self, t_open: float) -> dict[str, list[Any]]:
        """The flap walls' prescribed motions for an opening at ``t_open`` (s), by wall name."""
        from demcal.motion import Rotate, Translate

        fl, zb = self.flap, self.plate_bottom
        if fl.kind == "slide":
            travel = 3.0 * self.lower.depth
            return {"flap": [Translate((0.0, fl.speed, 0.0), start=t_open, stop=t_open + travel / fl.speed)]}
        if fl.kind == "instant":
            return {"flap": [Translate((0.0, 0.0, -20.0), start=t_open, stop=t_open + 0.5 * zb / 20.0)]}
        omega = math.radians(fl.angle_deg) / fl.time
        h = self.hinge
        # Right-hand rule: the front leaf (y < 0, hinged at y = −h) turns about −x to swing its
        # free edge down; the back leaf about +x.
        return {"flap_front": [Rotate((0.0, -h, zb), (-1.0, 0.0, 0.0), omega, start=t_open, stop=t_open + fl.time)],
                "flap_back": [Rotate((0.0, h, zb), (1.0, 0.0, 0.0), omega, start=t_open, stop=t_open + fl.time)]}

    @property
    def opening_time(self) -> float:
        """How long the flap takes to clear the slot, s."""
        fl = self.flap
        if fl.kind == "slide":
            return (self.upper.depth + 0.02) / fl.speed
        if fl.kind == "instant":
            return 0.0
        return fl.time


def _number(key: str, v: Any) -> Any:
    """YAML numbers such as ``1e7`` arrive as text; numeric keys are read as numbers."""
    if key.endswith(".kind"):
        return str(v)
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            raise _error(key, v, "must be a number") from None
    if key.endswith(".count") and isinstance(v, float) and v.is_integer():
        return int(v)
    return v


def _quad(a: tuple[float, float, float], b: tuple[float, float, float], c: tuple[float, float, float],
          d: tuple[float, float, float]) -> np.ndarray:
    return np.array([a, b, c, d], float)


def _rect_z(x0: float, x1: float, y0: float, y1: float, z: float) -> np.ndarray:
    return _quad((x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z))


def _rect_x(x: float, y0: float, y1: float, z0: float, z1: float) -> np.ndarray:
    return _quad((x, y0, z0), (x, y1, z0), (x, y1, z1), (x, y0, z1))


def _rect_y(y: float, x0: float, x1: float, z0: float, z1: float) -> np.ndarray:
    return _quad((x0, y, z0), (x1, y, z0), (x1, y, z1), (x0, y, z1))


def _mesh(quads: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Quads (4 vertices each, in order around) as one triangle mesh; degenerate quads dropped."""
    quads = [q for q in quads if np.linalg.norm(np.cross(q[1] - q[0], q[3] - q[0])) > 1e-12]
    v = np.concatenate(quads)
    t = np.concatenate([np.array([[0, 1, 2], [0, 2, 3]]) + 4 * k for k in range(len(quads))])
    return v, t


PRESETS: dict[str, Rig] = {
    "seed": Rig("seed", UpperBox(1.0, 0.10, 0.62), LowerBox(1.0, 0.16, 0.18, 0.0), Outlet(0.11), Flap("slide", speed=0.5), Fill(count=32370)),
    "magdeburg": Rig("magdeburg", UpperBox(0.50, 0.10, 0.50), LowerBox(0.58, 0.18, 0.78, 0.18), Outlet(0.10, 0.0, 0.020, 20.0),
                     Flap("trapdoor", angle_deg=90.0, time=0.2, hinge=0.107), Fill()),
    "magdeburg-closed": Rig("magdeburg-closed", UpperBox(0.50, 0.10, 0.50), LowerBox(1.2, 0.16, 0.20, 0.0), Outlet(0.10, 0.0, 0.020, 20.0),
                            Flap("trapdoor", angle_deg=90.0, time=0.2, hinge=0.107), Fill()),
    "seed-filled": Rig("seed-filled", UpperBox(0.745, 0.10, 0.745), LowerBox(1.2, 0.16, 0.20, 0.0), Outlet(0.10, 0.0, 0.020, 20.0),
                       Flap("trapdoor", angle_deg=90.0, time=0.2, hinge=0.107), Fill(count=32370)),
}
