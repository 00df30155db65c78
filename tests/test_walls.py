"""Walls: planes, boxes, meshes and STL files, moving walls, wall loads, ParaView output."""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import demcal
from conftest import jittered_lattice, square_mesh

R = 0.005


def impact(add_wall, x0, v0=(0.3, 0.1, -1.0), w0=(0.0, 20.0, 0.0), dt=2e-6):
    """A sphere thrown at a wall (friction 0.4, e = 0.6); returns (velocity, spin) after."""
    sim = demcal.Simulation(dt, gravity=(0, 0, 0), threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=5e7, poisson_ratio=0.3)
    w = sim.add_material(density=2500.0, youngs_modulus=math.inf, poisson_ratio=0.3)
    sim.set_interaction(m, w, restitution=0.6, sliding_friction=0.4)
    sim.set_interaction(m, m, restitution=0.6, sliding_friction=0.4)
    add_wall(sim, w, m)
    sim.add_particles([[x0[0], x0[1], R + 1e-6]], [R], material=m, velocities=[v0], angular_velocities=[w0])
    seen = False
    for _ in range(20000):
        sim.step(10)
        n = len(sim.contacts()["i"])
        assert n <= 1, "one contact, never doubled"
        seen |= n == 1
        if seen and n == 0:
            return sim.velocities[-1], sim.angular_velocities[-1]
    raise AssertionError("no rebound")


@pytest.mark.parametrize("where, x0", [("face", (0.013, 0.021)), ("edge", (0.0, 0.021)), ("vertex", (0.05, 0.05)), ("diagonal", (0.012, 0.012))])
def test_mesh_rebound_equals_plane_rebound(where, x0):
    v, t = square_mesh()
    plane = impact(lambda s, w, m: s.add_plane((0, 0, 0), (0, 0, 1), material=w), x0)
    mesh = impact(lambda s, w, m: s.add_mesh(v, t, material=w), x0)
    for a, b in zip(plane, mesh):
        np.testing.assert_allclose(b, a, rtol=1e-3, atol=1e-3 * np.abs(a).max())


def test_wall_equals_huge_heavy_sphere():
    big = 1e5 * R
    plane = impact(lambda s, w, m: s.add_plane((0, 0, 0), (0, 0, 1), material=m), (0.0, 0.0))

    def partner(sim, w, m):
        # A sphere 10⁵ times larger and 10⁹ times denser than the projectile, same material law.
        heavy = sim.add_material(density=2.5e12, youngs_modulus=5e7, poisson_ratio=0.3)
        sim.set_interaction(m, heavy, restitution=0.6, sliding_friction=0.4)
        sim.add_particles([[0.0, 0.0, -big]], [big], material=heavy)

    sphere = impact(partner, (0.0, 0.0))
    for a, b in zip(plane, sphere):
        np.testing.assert_allclose(b, a, rtol=1e-3, atol=1e-3 * np.abs(a).max())


@pytest.mark.parametrize("kind", ["plane", "mesh"])
def test_rolling_without_resistance_keeps_zero_slip(kind):
    sim = demcal.Simulation(1e-5, threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.25)
    sim.set_interaction(m, w, restitution=0.5, sliding_friction=0.5)
    if kind == "plane":
        sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    else:
        v, t = square_mesh(8, 2.0)
        sim.add_mesh(v, t, material=w)
    delta = (2500 * 4 / 3 * math.pi * R**3 * 9.81 / (4 / 3 * 1e7 / (1 - 0.0625) * math.sqrt(R))) ** (2 / 3)
    v0 = 0.5
    sim.add_particles([[0.01, 0.013, R - delta]], [R], material=m, velocities=[[v0, 0, 0]], angular_velocities=[[0, v0 / R, 0]])
    sim.run(1.0)
    v, wy = sim.velocities[0, 0], sim.angular_velocities[0, 1]
    assert abs(v - v0) < 1e-3 * v0, "no resistance: speed kept"
    assert abs(v - wy * (R - delta / 2)) < 1e-3 * v0, "no slip at the contact point"


def bed(sim, m, n_side=6, spacing=0.0105, z0=0.01, seed=0):
    x = jittered_lattice(n_side, spacing, seed) + np.array([-0.5 * spacing * (n_side - 1), -0.5 * spacing * (n_side - 1), z0])
    rng = np.random.default_rng(seed)
    # A dense lattice: neighbours may start overlapping by up to ~6 % of a radius, on purpose.
    return sim.add_particles(x, rng.uniform(0.0045, 0.005, len(x)), material=m, max_overlap=0.1)


def test_settled_bed_weighs_m_g_on_its_floor():
    sim = demcal.Simulation(2e-5, threads=2)
    m = sim.add_material(density=2500.0, youngs_modulus=5e6, poisson_ratio=0.25)
    floor_mat = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.25)
    side_mat = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.25)
    sim.set_interaction(m, m, restitution=0.3, sliding_friction=0.5)
    sim.set_interaction(m, floor_mat, restitution=0.3, sliding_friction=0.5)
    sim.set_interaction(m, side_mat, restitution=0.3, sliding_friction=0.0)  # frictionless sides: no Janssen arching
    floor = sim.add_plane((0, 0, 0), (0, 0, 1), material=floor_mat)
    sides = sim.add_box((-0.035, -0.035, -1.0), (0.035, 0.035, 1.0), material=side_mat, inside=True)
    bed(sim, m)
    sim.run(0.6)
    # Translational KE: spin about a contact normal (here a corner pellet twisting on the floor)
    # is resisted by no model in SPEC §5 and may persist in a settled bed.
    ke = sim.kinetic_energy()[0]
    weight = sim.masses.sum() * 9.81
    fz = sim.wall_force(floor)[2]
    assert ke < 1e-6, f"settled (translational KE {ke:.2e} J)"
    assert fz == pytest.approx(-weight, rel=5e-3), "the bed pushes down on the floor with its weight"
    assert abs(sim.wall_force(sides)[2]) < 1e-3 * weight


def test_wall_torque_of_a_resting_sphere():
    sim = demcal.Simulation(1e-5, threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.25)
    sim.set_interaction(m, w, restitution=0.3, sliding_friction=0.5)
    floor = sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    sim.add_particles([[0.03, -0.02, R]], [R], material=m)
    sim.run(0.2)
    weight = sim.masses[0] * 9.81
    np.testing.assert_allclose(sim.wall_force(floor), [0, 0, -weight], rtol=1e-6, atol=1e-9)
    x = sim.contacts()["point"][0]
    np.testing.assert_allclose(sim.wall_torque(floor), np.cross(x, [0, 0, -weight]), rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(sim.wall_torque(floor, about=x), 0.0, atol=1e-9 * weight)


def test_sliding_flap_releases_the_bed():
    sim = demcal.Simulation(2e-5, threads=2)
    m = sim.add_material(density=2500.0, youngs_modulus=5e6, poisson_ratio=0.25)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.25)
    for b in (m, w):
        sim.set_interaction(m, b, restitution=0.3, sliding_friction=0.5)
    v, t = square_mesh(2, 0.1)
    flap = sim.add_mesh(v, t, material=w, motion=demcal.motion.Translate((0.0, 1.0, 0.0), start=0.8, stop=1.0))
    box = sim.add_box((-0.035, -0.035, -1.0), (0.035, 0.035, 1.0), material=w, inside=True)
    bed(sim, m, n_side=5)
    # Settled (by 0.3 s the bed still bounces: the flap's load swings between 0.9 and 1.6 m g).
    sim.run(0.8)
    assert sim.positions[:, 2].min() > 0.0, "the flap holds the bed"
    assert np.abs(sim.velocities).max() < 0.03, "the bed has settled"
    weight = sim.masses.sum() * 9.81
    held, side = -sim.wall_force(flap)[2], -sim.wall_force(box)[2]
    # The walls carry the weight (their friction a little of it, the flap the rest).
    assert held + side == pytest.approx(weight, rel=0.01)
    assert held == pytest.approx(weight, rel=0.05)
    sim.run(0.3)
    np.testing.assert_allclose(sim.wall_vertices(flap)[:, 1] - v[:, 1], 0.2, atol=1e-9)
    assert np.all(sim.positions[:, 2] < 0.0), "released: every particle has fallen below the flap"


def drum(n=24, radius=0.05, depth=0.04):
    """A closed cylinder about the y axis: 2n side triangles and two end caps."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([radius * np.cos(a), np.zeros(n), radius * np.sin(a)])
    v = np.concatenate([ring + [0, -depth / 2, 0], ring + [0, depth / 2, 0], [[0, -depth / 2, 0], [0, depth / 2, 0]]])
    t = []
    for k in range(n):
        k1 = (k + 1) % n
        t += [[k, k1, n + k1], [k, n + k1, n + k], [2 * n, k1, k], [2 * n + 1, n + k, n + k1]]
    return v, np.array(t)


def drum_run(omega):
    sim = demcal.Simulation(2e-5, threads=2)
    m = sim.add_material(density=2500.0, youngs_modulus=5e6, poisson_ratio=0.25)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.25)
    for b in (m, w):
        sim.set_interaction(m, b, restitution=0.3, sliding_friction=0.6, rolling=demcal.rolling.model("C", mu_r=0.1))
    v, t = drum()
    motion = demcal.motion.Rotate((0, 0, 0), (0, 1, 0), omega, start=0.2) if omega else None
    sim.add_mesh(v, t, material=w, motion=motion)
    g = np.arange(-0.03, 0.0301, 0.01)
    x = np.array([[a, b, c] for a in g for b in (-0.01, 0.0, 0.01) for c in np.arange(-0.04, 0.001, 0.01) if math.hypot(a, c) < 0.04])
    sim.add_particles(x, np.full(len(x), 0.0045), material=m)
    sim.run(0.8)
    return sim


def test_rotating_drum_lifts_particles():
    still, turning = drum_run(0.0), drum_run(3.0)
    # Rotation about +y turns the drum wall from +x towards −z at the bottom... the bed is
    # carried up on the side the wall rises: with ω along +y, points at the bottom (z < 0)
    # move along −x (ω × r = ω ŷ × (−z ẑ)), so the bed climbs the −x side.
    def com(s):
        return (s.masses[:, None] * s.positions).sum(0) / s.masses.sum()
    assert com(turning)[2] > com(still)[2] + 1e-3, "the bed's centre of mass is lifted"
    assert com(turning)[0] < com(still)[0] - 3e-3, "towards the rising side"
    assert np.all(np.hypot(turning.positions[:, 0], turning.positions[:, 2]) < 0.05), "nobody escapes the drum"


def test_stl_round_trip(tmp_path):
    v, t = drum()
    for binary in (True, False):
        path = tmp_path / f"drum_{binary}.stl"
        demcal._core.write_stl(path, v, t, binary=binary)
        v2, t2 = demcal._core.read_stl(path)
        assert len(t2) == len(t)
        np.testing.assert_allclose(v2.reshape(-1, 3, 3), v[t], atol=1e-7 if binary else 1e-12)
        sim = demcal.Simulation(1e-5)
        w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.3)
        wid = sim.add_stl(path, material=w, scale=2.0, offset=(1, 0, 0))
        np.testing.assert_allclose(np.sort(sim.wall_vertices(wid)[:, 0]), np.sort(2 * v[:, 0] + 1), atol=1e-6)


def test_bad_geometry_input_is_named(tmp_path):
    sim = demcal.Simulation(1e-5)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.3)
    with pytest.raises(demcal.GeometryError, match="nope.stl") as err:
        sim.add_stl(tmp_path / "nope.stl", material=w)
    assert isinstance(err.value, ValueError)
    bad = tmp_path / "corrupt.stl"
    bad.write_bytes(b"\x00\x01garbage" * 20)
    with pytest.raises(demcal.GeometryError, match="corrupt.stl"):
        sim.add_stl(bad, material=w)
    txt = tmp_path / "cut.stl"
    txt.write_text("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n")
    with pytest.raises(demcal.GeometryError, match="cut.stl"):
        sim.add_stl(txt, material=w)
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]], float)
    with pytest.warns(demcal.GeometryWarning, match="dropped 1 degenerate"):
        sim.add_mesh(v, [[0, 1, 2], [0, 1, 3]], material=w)
    with pytest.raises(demcal.GeometryError, match="degenerate"):
        sim.add_mesh(v, [[0, 1, 3]], material=w)
    with pytest.raises(demcal.GeometryError, match="beyond"):
        sim.add_mesh(v, [[0, 1, 7]], material=w)
    with pytest.raises(demcal.ParameterError, match="triangles"):
        sim.add_mesh(v, [[0, 1, -2]], material=w)
    with pytest.raises(demcal.ParameterError) as e:
        demcal.motion.Rotate((0, 0, 0), (0, 0, 0), 1.0)
    assert e.value.parameter == "axis"
    with pytest.raises(demcal.ParameterError) as e:
        demcal.motion.Translate((1, 0, 0), start=2.0, stop=1.0)
    assert e.value.parameter == "stop"
    with pytest.raises(demcal.ParameterError) as e:
        sim.add_box((0, 0, 0), (1, 0, 1), material=w)
    assert e.value.parameter == "lo"
    with pytest.raises(demcal.ParameterError, match="motion"):
        sim.add_box((0, 0, 0), (1, 1, 1), material=w, motion="spin")
    with pytest.raises(demcal.ParameterError, match="wall_id"):
        sim.wall_force(99)
    assert sim.n_walls == 1


def test_vtk_output(tmp_path, glass_sim):
    sim, m, w = glass_sim
    sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    sim.add_box((-0.1, -0.1, -0.1), (0.1, 0.1, 0.5), material=w)
    v, t = square_mesh(2, 0.05)
    sim.add_mesh(v + [0, 0, 0.2], t, material=w)
    sim.add_particles([[0, 0, 0.05], [0.02, 0, 0.05]], [0.01, 0.01], material=m)
    with demcal.vtk.VtkWriter(tmp_path) as out:
        for _ in range(3):
            sim.step(10)
            out.write(sim)
    pvd = ET.parse(tmp_path / "particles.pvd").getroot()
    assert len(pvd.findall(".//DataSet")) == 3
    piece = ET.parse(tmp_path / "particles_00002.vtp").getroot().find(".//Piece")
    assert piece.get("NumberOfPoints") == "2"
    names = {d.get("Name") for d in piece.iter("DataArray")}
    assert {"id", "radius", "velocity", "angular_velocity", "material", "force"} <= names
    walls = ET.parse(tmp_path / "walls_00000.vtp").getroot().find(".//Piece")
    assert walls.get("NumberOfPolys") == str(2 + 10 + len(t))  # the box that holds them without its +z face


def _decode(array: ET.Element, compressed: bool) -> np.ndarray:
    """A base64 binary DataArray of VTK XML (UInt64 header), decoded as its own reader would:
    the byte count (or zlib's block table), then the little-endian values."""
    import base64
    import zlib

    text = array.text or ""
    dtype = {"Float64": "<f8", "Int64": "<i8"}[array.get("type")]
    if compressed:
        header = np.frombuffer(base64.b64decode(text[:44]), dtype="<u8")  # 4 UInt64 = 32 bytes = 44 base64 characters
        assert header[0] == 1
        raw = zlib.decompress(base64.b64decode(text[44:]))
        assert len(raw) == header[1]
    else:
        data = base64.b64decode(text)
        n = int(np.frombuffer(data[:8], dtype="<u8")[0])
        raw = data[8:8 + n]
        assert len(data) == 8 + n
    a = np.frombuffer(raw, dtype=dtype)
    comps = int(array.get("NumberOfComponents"))
    return a.reshape(-1, comps) if comps > 1 else a


@pytest.mark.parametrize("compress", [False, True])
def test_vtk_files_are_binary_and_hold_the_state_bit_for_bit(tmp_path, glass_sim, compress):
    sim, m, w = glass_sim
    sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    sim.add_particles([[0, 0, 0.0099], [0.0199, 0, 0.0099], [0.2, 0, 0.05]], [0.01, 0.01, 0.01], material=m)
    sim.step(5)
    with demcal.vtk.VtkWriter(tmp_path, compress=compress) as out:
        out.write(sim)
        out.write(sim)  # the same time again: replaces the frame, a series lists each time once
    assert len(ET.parse(tmp_path / "particles.pvd").getroot().findall(".//DataSet")) == 1
    root = ET.parse(tmp_path / "particles_00000.vtp").getroot()
    assert root.get("header_type") == "UInt64" and (root.get("compressor") == "vtkZLibDataCompressor") == compress
    arrays = {d.get("Name"): d for d in root.iter("DataArray")}
    assert all(d.get("format") == "binary" for d in arrays.values())
    points = root.find(".//Points/DataArray")
    np.testing.assert_array_equal(_decode(points, compress), sim.positions)
    for name, want in (("velocity", sim.velocities), ("radius", sim.radii), ("diameter", 2 * sim.radii), ("mass", sim.masses),
                       ("id", sim.ids)):
        np.testing.assert_array_equal(_decode(arrays[name], compress), want)
    # The two touching spheres have one particle contact each; the lone one none (walls not counted).
    np.testing.assert_array_equal(_decode(arrays["coordination"], compress), [1, 1, 0])


@pytest.mark.parametrize("compress", [False, True])
def test_vtk_files_read_back_with_the_vtk_library(tmp_path, glass_sim, compress):
    """ParaView's own reader (the vtk package) reads the particles and walls back: points and
    arrays equal the simulation's, walls carry names, kinds and box faces, and the box that holds
    particles has no +z face (the one ParaView's default camera sees first)."""
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    sim, m, w = glass_sim
    sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    sim.add_box((-0.1, -0.1, -0.1), (0.1, 0.1, 0.5), material=w)
    sim.add_box((0.2, 0.2, 0.2), (0.3, 0.3, 0.3), material=w, inside=False)
    v, t = square_mesh(2, 0.05)
    sim.add_mesh(v + [0, 0, 0.2], t, material=w)
    sim.add_particles([[0, 0, 0.0099], [0.0199, 0, 0.0099], [0.05, 0.05, 0.05]], [0.01, 0.01, 0.01], material=m)
    sim.step(5)
    writer = demcal.vtk.VtkWriter(tmp_path, compress=compress)
    writer.wall_names = {0: "floor", 1: "bin", 3: "chute"}
    writer.write(sim)

    def read(name):
        r = vtk.vtkXMLPolyDataReader()
        r.SetFileName(str(tmp_path / name))
        r.Update()
        return r.GetOutput()

    parts = read("particles_00000.vtp")
    np.testing.assert_array_equal(vtk_to_numpy(parts.GetPoints().GetData()), sim.positions)
    pd = parts.GetPointData()
    for name, want in (("id", sim.ids), ("diameter", 2 * sim.radii), ("velocity", sim.velocities), ("mass", sim.masses)):
        np.testing.assert_array_equal(vtk_to_numpy(pd.GetArray(name)), want)
    np.testing.assert_array_equal(vtk_to_numpy(pd.GetArray("coordination")), [1, 1, 0])
    assert parts.GetNumberOfVerts() == 3

    walls = read("walls_00000.vtp")
    cd = walls.GetCellData()
    wall, kind, face = (vtk_to_numpy(cd.GetArray(n)) for n in ("wall", "kind", "face"))
    fd = walls.GetFieldData()
    names = [fd.GetAbstractArray("wall_name").GetValue(k) for k in range(4)]
    kinds = [fd.GetAbstractArray("wall_kind").GetValue(k) for k in range(4)]
    assert names == ["floor", "bin", "wall 2", "chute"] and kinds == ["plane", "box", "box-outside", "mesh"] == sim.wall_kinds
    assert [int((wall == k).sum()) for k in range(4)] == [2, 10, 12, len(t)]
    assert set(kind[wall == 2]) == {demcal.vtk.WALL_KINDS.index("box-outside")}
    assert sorted(set(face[wall == 1])) == [0, 2, 3, 4, 5] and sorted(set(face[wall == 2])) == [0, 1, 2, 3, 4, 5]
    assert set(face[(wall == 0) | (wall == 3)]) == {-1}
    # Each box triangle lies on the face its code names (-z, +z, -y, +y, -x, +x).
    pts = vtk_to_numpy(walls.GetPoints().GetData())
    polys = vtk_to_numpy(walls.GetPolys().GetConnectivityArray()).reshape(-1, 3)
    lo, hi = np.array([0.2, 0.2, 0.2]), np.array([0.3, 0.3, 0.3])
    for tri, f in zip(polys[wall == 2], face[wall == 2]):
        axis, side = divmod(int(f), 2)
        axis = [2, 1, 0][axis]
        np.testing.assert_allclose(pts[tri, axis], (hi if side else lo)[axis])


@pytest.mark.parametrize("cells", [1, 16])
def test_history_carries_across_triangles(cells):
    """A sphere rolling to rest under model C crosses many shared edges of a fine mesh; its
    rolling spring (kept in the contact history) must follow it from triangle to triangle, or
    the stopping distance would grow with every reset. Same distance as on a plane to 1e-6."""

    def stop_distance(add_floor):
        sim = demcal.Simulation(1e-5, threads=1)
        m = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
        w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.25)
        sim.set_interaction(m, w, restitution=0.5, sliding_friction=0.5, rolling=demcal.rolling.model("C", mu_r=0.1))
        add_floor(sim, w)
        delta = (2500 * 4 / 3 * math.pi * R**3 * 9.81 / (4 / 3 * 1e7 / (1 - 0.0625) * math.sqrt(R))) ** (2 / 3)
        sim.add_particles([[-0.3, 0.013, R - delta]], [R], material=m, velocities=[[0.4, 0, 0]], angular_velocities=[[0, 0.4 / R, 0]])
        sim.run(0.8)
        return sim.positions[0, 0] + 0.3

    plane = stop_distance(lambda s, w: s.add_plane((0, 0, 0), (0, 0, 1), material=w))
    v, t = square_mesh(cells * 8, 1.0)
    mesh = stop_distance(lambda s, w: s.add_mesh(v, t, material=w))
    assert plane > 0.05
    assert mesh == pytest.approx(plane, rel=1e-6), (mesh, plane)
