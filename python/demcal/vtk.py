"""ParaView output: particles and walls as VTK XML PolyData (``.vtp``), and a ``.pvd`` time series.

>>> writer = demcal.vtk.VtkWriter("out/run")       # doctest: +SKIP
>>> for _ in range(100):                            # doctest: +SKIP
...     sim.run(0.01); writer.write(sim)
>>> writer.close()                                  # writes out/run/particles.pvd and walls.pvd

Particles carry id, radius, velocity, angular_velocity, material and force; walls carry their
wall id and material per triangle, at their current positions.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from demcal._core import Simulation

__all__ = ["VtkWriter", "write_particles", "write_walls"]


def _array(name: str, a: np.ndarray) -> str:
    a = np.asarray(a)
    comps = 1 if a.ndim == 1 else a.shape[1]
    kind = "Int64" if np.issubdtype(a.dtype, np.integer) else "Float64"
    body = " ".join(map(repr, a.ravel().tolist())) if kind == "Int64" else " ".join(f"{x:.9g}" for x in a.ravel())
    return f'<DataArray type="{kind}" Name="{name}" NumberOfComponents="{comps}" format="ascii">{body}</DataArray>'


def _polydata(points: np.ndarray, point_data: dict[str, np.ndarray], polys: np.ndarray | None = None,
              cell_data: dict[str, np.ndarray] | None = None) -> str:
    n = len(points)
    out = ['<?xml version="1.0"?>', '<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">', "<PolyData>"]
    n_polys = 0 if polys is None else len(polys)
    out.append(f'<Piece NumberOfPoints="{n}" NumberOfVerts="{n if polys is None else 0}" NumberOfPolys="{n_polys}">')
    out.append(f"<Points>{_array('Points', np.asarray(points, float).reshape(-1, 3))}</Points>")
    if point_data:
        out.append("<PointData>" + "".join(_array(k, v) for k, v in point_data.items()) + "</PointData>")
    if cell_data:
        out.append("<CellData>" + "".join(_array(k, v) for k, v in cell_data.items()) + "</CellData>")
    if polys is None:
        out.append(f"<Verts>{_array('connectivity', np.arange(n, dtype=np.int64))}{_array('offsets', np.arange(1, n + 1, dtype=np.int64))}</Verts>")
    else:
        p = np.asarray(polys, dtype=np.int64)
        out.append(f"<Polys>{_array('connectivity', p.ravel())}{_array('offsets', 3 * np.arange(1, len(p) + 1, dtype=np.int64))}</Polys>")
    out += ["</Piece>", "</PolyData>", "</VTKFile>"]
    return "\n".join(out)


def write_particles(sim: Simulation, path: str | os.PathLike[str]) -> None:
    """Writes the particles of `sim` to a ``.vtp`` file."""
    data = {
        "id": sim.ids,
        "radius": sim.radii,
        "velocity": sim.velocities,
        "angular_velocity": sim.angular_velocities,
        "material": sim.materials,
        "force": sim.forces,
    }
    Path(path).write_text(_polydata(sim.positions, data))


def write_walls(sim: Simulation, path: str | os.PathLike[str], plane_size: float = 1.0) -> None:
    """Writes every wall of `sim` (current positions) to one ``.vtp`` file."""
    pts, tris, wall, mat = [], [], [], []
    offset = 0
    materials = sim.wall_materials
    for w in range(sim.n_walls):
        v, t = sim.wall_surface(w, plane_size)
        pts.append(v)
        tris.append(t + offset)
        wall.append(np.full(len(t), w, dtype=np.int64))
        mat.append(np.full(len(t), materials[w], dtype=np.int64))
        offset += len(v)
    if not pts:
        pts, tris, wall, mat = [np.zeros((0, 3))], [np.zeros((0, 3), np.int64)], [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
    Path(path).write_text(_polydata(np.concatenate(pts), {}, np.concatenate(tris), {"wall": np.concatenate(wall), "material": np.concatenate(mat)}))


class VtkWriter:
    """Writes numbered ``.vtp`` snapshots of particles and walls into a folder and keeps
    ``particles.pvd`` and ``walls.pvd`` collections (time-stamped) up to date."""

    def __init__(self, folder: str | os.PathLike[str], plane_size: float = 1.0) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.plane_size = plane_size
        self.frames: list[tuple[float, str, str]] = []

    def write(self, sim: Simulation) -> None:
        """One snapshot at the simulation's current time."""
        k = len(self.frames)
        p, w = f"particles_{k:05d}.vtp", f"walls_{k:05d}.vtp"
        write_particles(sim, self.folder / p)
        write_walls(sim, self.folder / w, self.plane_size)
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
