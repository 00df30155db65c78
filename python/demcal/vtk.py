"""ParaView output: particles and walls as VTK XML PolyData (``.vtp``), and a ``.pvd`` time series.

>>> writer = demcal.vtk.VtkWriter("out/run")       # doctest: +SKIP
>>> for _ in range(100):                            # doctest: +SKIP
...     sim.run(0.01); writer.write(sim)
>>> writer.close()                                  # writes out/run/particles.pvd and walls.pvd

The files are VTK XML in base64 binary (``compress=True``: zlib-compressed blocks too), which
ParaView reads directly. Particles carry id, radius, diameter, mass, velocity, angular_velocity,
material, force and coordination (particle contacts). Walls, at their current positions, carry
per triangle their wall id, material, kind (:data:`WALL_KINDS`) and, for boxes, the face (0-5:
−z, +z, −y, +y, −x, +x; −1 elsewhere), so a Threshold on ``face`` or ``wall`` hides any of them;
the file's field data names each wall (``wall_name``, from :attr:`VtkWriter.wall_names` or
``wall <id>``) and its kind (``wall_kind``). A box holding particles is drawn without its +z
face, the one ParaView's default camera (looking down −z) would see first, so the particles
inside are in view when the file opens.
"""

from __future__ import annotations

import base64
import os
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from demcal._core import Simulation

__all__ = ["VtkWriter", "write_particles", "write_walls", "coordination", "WALL_KINDS"]

#: The codes of the walls' ``kind`` cell data (``Simulation.wall_kinds``).
WALL_KINDS = ("plane", "box", "box-outside", "mesh")

#: The face of a box ParaView's default camera looks at (+z): left out of boxes that hold particles.
_HIDDEN_FACE = 1


def _encode(raw: bytes, compress: bool) -> str:
    """`raw` in VTK's base64 binary format: a UInt64 byte count then the bytes, or (compressed)
    zlib's block table then the zlib stream."""
    if compress:
        packed = zlib.compress(raw, 6)
        # One block: [number of blocks, block size, last block size, compressed size of each].
        header = np.array([1, len(raw), len(raw), len(packed)], dtype="<u8").tobytes()
        return base64.b64encode(header).decode() + base64.b64encode(packed).decode()
    return base64.b64encode(np.array([len(raw)], dtype="<u8").tobytes() + raw).decode()


def _array(name: str, a: np.ndarray, compress: bool = False) -> str:
    """A DataArray in VTK's base64 binary format: a UInt64 byte count (or, compressed, zlib's
    block header), then the little-endian data."""
    a = np.ascontiguousarray(a)
    comps = 1 if a.ndim == 1 else a.shape[1]
    if np.issubdtype(a.dtype, np.integer):
        kind, a = "Int64", a.astype("<i8", copy=False)
    else:
        kind, a = "Float64", a.astype("<f8", copy=False)
    body = _encode(a.tobytes(), compress)
    return f'<DataArray type="{kind}" Name="{name}" NumberOfComponents="{comps}" format="binary">{body}</DataArray>'


def _strings(name: str, values: list[str], compress: bool = False) -> str:
    """A String DataArray (each value's UTF-8 bytes and a NUL), in the same binary layout."""
    body = _encode(b"".join(v.encode() + b"\0" for v in values), compress)
    return f'<DataArray type="String" Name="{name}" NumberOfTuples="{len(values)}" format="binary">{body}</DataArray>'


def _polydata(points: np.ndarray, point_data: dict[str, np.ndarray], polys: np.ndarray | None = None,
              cell_data: dict[str, np.ndarray] | None = None, compress: bool = False, field_data: dict[str, list[str]] | None = None) -> str:
    n = len(points)
    compressor = ' compressor="vtkZLibDataCompressor"' if compress else ""
    out = ['<?xml version="1.0"?>',
           f'<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64"{compressor}>', "<PolyData>"]
    if field_data:
        out.append("<FieldData>" + "".join(_strings(k, v, compress) for k, v in field_data.items()) + "</FieldData>")
    n_polys = 0 if polys is None else len(polys)
    out.append(f'<Piece NumberOfPoints="{n}" NumberOfVerts="{n if polys is None else 0}" NumberOfPolys="{n_polys}">')
    out.append(f"<Points>{_array('Points', np.asarray(points, float).reshape(-1, 3), compress)}</Points>")
    if point_data:
        out.append("<PointData>" + "".join(_array(k, v, compress) for k, v in point_data.items()) + "</PointData>")
    if cell_data:
        out.append("<CellData>" + "".join(_array(k, v, compress) for k, v in cell_data.items()) + "</CellData>")
    if polys is None:
        conn, offsets = np.arange(n, dtype=np.int64), np.arange(1, n + 1, dtype=np.int64)
        out.append(f"<Verts>{_array('connectivity', conn, compress)}{_array('offsets', offsets, compress)}</Verts>")
    else:
        p = np.asarray(polys, dtype=np.int64)
        offsets = 3 * np.arange(1, len(p) + 1, dtype=np.int64)
        out.append(f"<Polys>{_array('connectivity', p.ravel(), compress)}{_array('offsets', offsets, compress)}</Polys>")
    out += ["</Piece>", "</PolyData>", "</VTKFile>"]
    return "\n".join(out)


def coordination(sim: Simulation) -> np.ndarray:
    """Each particle's number of particle contacts (walls not counted), in row order."""
    c = sim.contacts()
    rows = np.searchsorted(sim.ids, c["i"])
    n = np.bincount(rows, minlength=sim.n_particles)
    j = np.asarray(c["j"])
    pj = j[j >= 0]
    return n - np.bincount(rows[j < 0], minlength=sim.n_particles) + np.bincount(np.searchsorted(sim.ids, pj), minlength=sim.n_particles)


def write_particles(sim: Simulation, path: str | os.PathLike[str], compress: bool = False) -> None:
    """Writes the particles of `sim` to a ``.vtp`` file (base64 binary; zlib-compressed with
    `compress`)."""
    data = {
        "id": sim.ids,
        "radius": sim.radii,
        "diameter": 2.0 * sim.radii,
        "mass": sim.masses,
        "velocity": sim.velocities,
        "angular_velocity": sim.angular_velocities,
        "material": sim.materials,
        "force": sim.forces,
        "coordination": coordination(sim),
    }
    Path(path).write_text(_polydata(sim.positions, data, compress=compress))


def write_walls(sim: Simulation, path: str | os.PathLike[str], plane_size: float = 1.0, compress: bool = False,
                names: dict[int, str] | None = None) -> None:
    """Writes every wall of `sim` (current positions) to one ``.vtp`` file, with the cell and
    field data of the module documentation; `names` names walls by id."""
    pts, tris, cells = [], [], []
    offset = 0
    materials, kinds = sim.wall_materials, sim.wall_kinds
    for w in range(sim.n_walls):
        v, t = sim.wall_surface(w, plane_size)
        face = np.repeat(np.arange(6), 2) if kinds[w] in ("box", "box-outside") else np.full(len(t), -1)
        keep = face != _HIDDEN_FACE if kinds[w] == "box" else np.ones(len(t), bool)
        t, face = np.asarray(t)[keep], face[keep]
        pts.append(v)
        tris.append(t + offset)
        cells.append(np.column_stack([np.full(len(t), w), np.full(len(t), materials[w]), np.full(len(t), WALL_KINDS.index(kinds[w])), face]))
        offset += len(v)
    if pts:
        p, t, c = np.concatenate(pts), np.concatenate(tris), np.concatenate(cells).astype(np.int64)
    else:
        p, t, c = np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 4), np.int64)
    cell_data = {"wall": c[:, 0], "material": c[:, 1], "kind": c[:, 2], "face": c[:, 3]}
    field = {"wall_name": [(names or {}).get(w, f"wall {w}") for w in range(sim.n_walls)], "wall_kind": list(kinds)}
    Path(path).write_text(_polydata(p, {}, t, cell_data, compress, field_data=field if sim.n_walls else None))


class VtkWriter:
    """Writes numbered ``.vtp`` snapshots of particles and walls into a folder and keeps
    ``particles.pvd`` and ``walls.pvd`` collections (time-stamped) up to date."""

    def __init__(self, folder: str | os.PathLike[str], plane_size: float = 1.0, compress: bool = False) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.plane_size = plane_size
        self.compress = compress
        self.frames: list[tuple[float, str, str]] = []
        #: Names of walls by id, written into the walls' field data (scenes set their own).
        self.wall_names: dict[int, str] = {}

    def write(self, sim: Simulation) -> None:
        """One snapshot at the simulation's current time (a second snapshot at the same time
        replaces the first: a series lists each time once)."""
        if self.frames and self.frames[-1][0] == sim.time:
            _, p, w = self.frames.pop()
        else:
            k = len(self.frames)
            p, w = f"particles_{k:05d}.vtp", f"walls_{k:05d}.vtp"
        write_particles(sim, self.folder / p, self.compress)
        write_walls(sim, self.folder / w, self.plane_size, self.compress, names=self.wall_names)
        self.frames.append((sim.time, p, w))
        self._collections()

    def _collections(self) -> None:
        for name, col in (("particles.pvd", 1), ("walls.pvd", 2)):
            rows = "\n".join(f'<DataSet timestep="{f[0]:.9g}" part="0" file="{f[col]}"/>' for f in self.frames)
            (self.folder / name).write_text(f'<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n<Collection>\n{rows}\n</Collection>\n</VTKFile>\n')

    def close(self) -> None:
        """Finishes the collections (they are kept current after every snapshot)."""
        self._collections()

    def __enter__(self) -> "VtkWriter":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
