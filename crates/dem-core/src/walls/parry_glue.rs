//! Triangle-mesh walls through parry: the only module that names a parry type.
//!
//! The mesh keeps its vertices in the wall's own frame. A sphere's candidate triangles come from
//! parry's bounding-volume hierarchy (only triangles whose box meets the sphere's box are
//! tested); each candidate's closest point comes from parry's triangle projection, and its
//! barycentric coordinates say whether it lies inside the face, on an edge or on a vertex.
//!
//! One contact per touched feature: every face contact is kept; an edge or vertex contact is kept
//! once (adjacent triangles report the same edge or vertex) and only if no kept face contact
//! belongs to a triangle that owns that edge or vertex. So a sphere over a flat region made of
//! several triangles gets one contact equal to the plane's, a sphere on a convex edge or corner
//! gets one contact along the line to the closest point, and a sphere in a concave corner gets
//! one contact per face.

use crate::error::{DemError, Result};
use crate::math::Vec3;
use crate::walls::WallContact;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::Point;
use parry3d_f64::query::PointQueryWithLocation;
use parry3d_f64::shape::{TriMesh, TriMeshFlags};
use std::cell::RefCell;
use std::collections::HashMap;

/// What the mesh builder changed in the input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MeshReport {
    /// Vertices merged with an identical one (STL files repeat every vertex).
    pub merged_vertices: usize,
    /// Triangles dropped as degenerate (repeated vertex or zero area).
    pub dropped_triangles: usize,
}

/// A triangle mesh in its own frame, with topology for de-duplicating contacts.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(into = "MeshData", try_from = "MeshData")]
pub struct MeshShape {
    mesh: TriMesh,
    /// Bounding box of the vertices (mesh frame): spheres clear of it skip the BVH query.
    lo: Vec3,
    hi: Vec3,
}

/// What a checkpoint keeps of a mesh: the welded vertices and triangles and the bounds; the
/// BVH is rebuilt from them on load (the same build, so the same queries).
#[derive(serde::Serialize, serde::Deserialize)]
struct MeshData {
    vertices: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
    lo: Vec3,
    hi: Vec3,
}

impl From<MeshShape> for MeshData {
    fn from(m: MeshShape) -> Self {
        MeshData { vertices: m.mesh.vertices().iter().map(|p| [p.x, p.y, p.z]).collect(), triangles: m.mesh.indices().to_vec(), lo: m.lo, hi: m.hi }
    }
}

impl TryFrom<MeshData> for MeshShape {
    type Error = String;
    fn try_from(d: MeshData) -> std::result::Result<Self, String> {
        // parry indexes the vertices while it builds: an index out of range must not reach it.
        if let Some(k) = d.triangles.iter().position(|t| t.iter().any(|&i| i as usize >= d.vertices.len())) {
            return Err(format!("mesh triangle {k} = {:?} with {} vertices", d.triangles[k], d.vertices.len()));
        }
        if d.triangles.is_empty() {
            return Err("a mesh without triangles".into());
        }
        let v = d.vertices.iter().map(|p| Point::new(p[0], p[1], p[2])).collect();
        let mesh = TriMesh::with_flags(v, d.triangles, TriMeshFlags::empty()).map_err(|e| e.to_string())?;
        Ok(MeshShape { mesh, lo: d.lo, hi: d.hi })
    }
}

impl MeshShape {
    /// Whether a decoded mesh is one [`MeshShape::new`] could have made: finite vertices,
    /// triangles of three distinct vertices in range, bounds that hold the vertices.
    pub(crate) fn check(&self) -> std::result::Result<(), String> {
        let v = self.mesh.vertices();
        if let Some(k) = v.iter().position(|p| !p.coords.iter().all(|c| c.is_finite())) {
            return Err(format!("mesh vertex {k} is not finite"));
        }
        if let Some(k) = self.mesh.indices().iter().position(|t| t.iter().any(|&i| i as usize >= v.len()) || t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
            return Err(format!("mesh triangle {k} = {:?} with {} vertices", self.mesh.indices()[k], v.len()));
        }
        let inside = v.iter().all(|p| (0..3).all(|a| self.lo[a] <= p[a] && p[a] <= self.hi[a]));
        if !inside {
            return Err("mesh bounds do not hold its vertices".into());
        }
        Ok(())
    }
}

impl PartialEq for MeshShape {
    fn eq(&self, other: &Self) -> bool {
        self.mesh.vertices() == other.mesh.vertices() && self.mesh.indices() == other.mesh.indices()
    }
}

/// Where on a triangle a closest point lies, by global vertex ids.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Feature {
    Face(u32),
    Edge(u32, u32),
    Vertex(u32),
}

impl MeshShape {
    /// Builds a mesh: checks indices and coordinates, merges coincident vertices (relative
    /// tolerance 1e-9 of the bounding-box diagonal), drops degenerate triangles. `what` names the
    /// source (argument or file) in errors.
    pub fn new(vertices: &[Vec3], triangles: &[[u32; 3]], what: &str) -> Result<(Self, MeshReport)> {
        if let Some(v) = vertices.iter().find(|v| !v.iter().all(|c| c.is_finite())) {
            return Err(DemError::geometry(what, format!("non-finite vertex [{}, {}, {}]", v.x, v.y, v.z)));
        }
        if let Some(t) = triangles.iter().find(|t| t.iter().any(|&i| i as usize >= vertices.len())) {
            return Err(DemError::geometry(what, format!("triangle {t:?} refers to a vertex beyond the {} given", vertices.len())));
        }
        if triangles.is_empty() {
            return Err(DemError::geometry(what, "no triangles"));
        }
        let (mut lo, mut hi) = (vertices[0], vertices[0]);
        for v in vertices {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        let extent = (hi - lo).norm();
        if !extent.is_finite() {
            let big = vertices.iter().flat_map(|v| v.iter()).fold(0.0f64, |m, c| m.max(c.abs()));
            return Err(DemError::geometry(
                what,
                format!("coordinates up to {big:.3e} m overflow the mesh's arithmetic (its extent is not finite); give it in metres"),
            ));
        }
        let tol = 1e-9 * extent.max(f64::MIN_POSITIVE);
        // The builder's own tables get their room up front: a mesh too large for memory is a
        // `DemError::Memory`, not an abort (parry's tree, built last, is about as large again).
        let room = || format!("a mesh of {} vertices and {} triangles", vertices.len(), triangles.len());
        let mut index_of: HashMap<[i64; 3], u32> = HashMap::new();
        index_of.try_reserve(vertices.len()).map_err(|_| DemError::Memory { what: room(), bytes: vertices.len() * 32 })?;
        let mut welded: Vec<Point<f64>> = Vec::new();
        crate::error::try_room(&mut welded, vertices.len(), room)?;
        let remap: Vec<u32> = vertices
            .iter()
            .map(|v| {
                let key = [0, 1, 2].map(|k| ((v[k] - lo[k]) / tol).round() as i64);
                *index_of.entry(key).or_insert_with(|| {
                    welded.push(Point::from(*v));
                    welded.len() as u32 - 1
                })
            })
            .collect();
        let mut report = MeshReport { merged_vertices: vertices.len() - welded.len(), dropped_triangles: 0 };
        let mut tris = Vec::new();
        crate::error::try_room(&mut tris, triangles.len(), room)?;
        for t in triangles {
            let t = t.map(|i| remap[i as usize]);
            let (a, b, c) = (welded[t[0] as usize].coords, welded[t[1] as usize].coords, welded[t[2] as usize].coords);
            let area2 = (b - a).cross(&(c - a)).norm();
            if !area2.is_finite() {
                return Err(DemError::geometry(
                    what,
                    format!("triangle {t:?}: its area overflows (coordinates near {:.3e} m); give the mesh in metres", a.amax()),
                ));
            }
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || area2 <= tol * tol {
                report.dropped_triangles += 1;
            } else {
                tris.push(t);
            }
        }
        if tris.is_empty() {
            return Err(DemError::geometry(what, format!("all {} triangles are degenerate", triangles.len())));
        }
        let mesh = TriMesh::with_flags(welded, tris, TriMeshFlags::empty()).map_err(|e| DemError::geometry(what, e.to_string()))?;
        Ok((MeshShape { mesh, lo, hi }, report))
    }

    /// Vertices in the mesh frame.
    pub fn vertices(&self) -> Vec<Vec3> {
        self.mesh.vertices().iter().map(|p| p.coords).collect()
    }

    /// Triangles as vertex indices.
    pub fn triangles(&self) -> &[[u32; 3]] {
        self.mesh.indices()
    }

    /// Contacts of a sphere (centre `x` and radius `r` in the mesh frame), appended to `out`.
    pub fn contacts(&self, x: &Vec3, r: f64, out: &mut Vec<WallContact>) {
        if (0..3).any(|k| x[k] < self.lo[k] - r || x[k] > self.hi[k] + r) {
            return;
        }
        // Scratch buffers kept per thread: no allocation per query in steady state.
        thread_local! {
            static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
        }
        SCRATCH.with(|s| self.contacts_with(x, r, out, &mut s.borrow_mut()));
    }

    fn contacts_with(&self, x: &Vec3, r: f64, out: &mut Vec<WallContact>, scratch: &mut Scratch) {
        let p = Point::from(*x);
        let aabb = Aabb::new(Point::from(x - Vec3::repeat(r)), Point::from(x + Vec3::repeat(r)));
        let idx = self.mesh.indices();
        let Scratch { found, faces, kept } = scratch;
        found.clear();
        faces.clear();
        kept.clear();
        for t in self.mesh.bvh().intersect_aabb(&aabb) {
            let tri = self.mesh.triangle(t);
            let (proj, loc) = tri.project_local_point_and_get_location(&p, false);
            let q = proj.point.coords;
            let dist = (x - q).norm();
            if dist >= r {
                continue;
            }
            let v = idx[t as usize];
            let bc = loc.barycentric_coordinates().unwrap_or([1.0 / 3.0; 3]);
            let eps = 1e-12;
            let mut on = [0usize; 3];
            let mut n_on = 0;
            for (k, &b) in bc.iter().enumerate() {
                if b > eps {
                    on[n_on] = k;
                    n_on += 1;
                }
            }
            let feature = match n_on {
                1 => Feature::Vertex(v[on[0]]),
                2 => {
                    let (a, b) = (v[on[0]], v[on[1]]);
                    Feature::Edge(a.min(b), a.max(b))
                }
                _ => Feature::Face(t),
            };
            found.push((feature, q, dist, t));
        }
        // Closest first; a later candidate is dropped if it repeats a feature, belongs to a touched
        // face, or lies in the tangent plane of a contact already kept (a flat neighbourhood).
        found.sort_by(|a, b| a.2.total_cmp(&b.2).then(a.3.cmp(&b.3)));
        faces.extend(found.iter().filter_map(|f| if let Feature::Face(t) = f.0 { Some(t) } else { None }));
        let owns = |t: u32, vs: &[u32]| vs.iter().all(|v| idx[t as usize].contains(v));
        let tol = 1e-9 * r;
        for (feature, q, dist, t) in found.iter() {
            let normal = if *dist > 0.0 {
                (x - q) / *dist
            } else {
                let [a, b, c] = idx[*t as usize].map(|k| self.mesh.vertices()[k as usize].coords);
                (b - a).cross(&(c - a)).normalize()
            };
            let duplicate = kept.iter().any(|k| k.0 == *feature);
            let owned = match feature {
                Feature::Face(_) => false,
                Feature::Edge(i, j) => faces.iter().any(|&f| owns(f, &[*i, *j])),
                Feature::Vertex(i) => faces.iter().any(|&f| owns(f, &[*i])),
            };
            let in_kept_plane = kept.iter().any(|(_, kq, kn)| kn.dot(&(q - kq)).abs() <= tol);
            if duplicate || owned || in_kept_plane {
                continue;
            }
            kept.push((*feature, *q, normal));
            out.push(WallContact { normal, overlap: r - dist });
        }
    }
}

/// Per-thread buffers of a mesh query: candidates (feature, closest point, distance, triangle),
/// touched faces, kept contacts (feature, point, normal).
#[derive(Default)]
struct Scratch {
    found: Vec<(Feature, Vec3, f64, u32)>,
    faces: Vec<u32>,
    kept: Vec<(Feature, Vec3, Vec3)>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The square [0, 2]² at z = 0 made of eight triangles around its centre vertex.
    fn square() -> MeshShape {
        let v = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(1.0, 2.0, 0.0),
            Vec3::new(2.0, 2.0, 0.0),
        ];
        let t = vec![[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [3, 4, 7], [3, 7, 6], [4, 5, 8], [4, 8, 7]];
        MeshShape::new(&v, &t, "square").unwrap().0
    }

    #[test]
    fn flat_region_gives_one_plane_contact_at_face_edge_and_vertex() {
        let m = square();
        for x in [Vec3::new(0.7, 0.2, 0.3), Vec3::new(1.0, 0.5, 0.3), Vec3::new(0.5, 0.5, 0.3), Vec3::new(1.0, 1.0, 0.3)] {
            let mut out = Vec::new();
            m.contacts(&x, 0.4, &mut out);
            assert_eq!(out.len(), 1, "at {x:?}: {out:?}");
            assert!((out[0].normal - Vec3::z()).norm() < 1e-12);
            assert!((out[0].overlap - 0.1).abs() < 1e-12);
        }
    }

    #[test]
    fn convex_edge_and_corner_give_one_contact_towards_the_closest_point() {
        let m = square();
        let mut out = Vec::new();
        m.contacts(&Vec3::new(2.2, 1.3, 0.2), 0.4, &mut out);
        assert_eq!(out.len(), 1);
        let d = (0.2f64 * 0.2 + 0.2 * 0.2).sqrt();
        assert!((out[0].overlap - (0.4 - d)).abs() < 1e-12);
        out.clear();
        m.contacts(&Vec3::new(2.1, 2.1, 0.1), 0.4, &mut out);
        assert_eq!(out.len(), 1);
        assert!((out[0].normal - Vec3::new(1.0, 1.0, 1.0).normalize()).norm() < 1e-12);
    }

    #[test]
    fn welding_and_degenerate_triangles_are_reported() {
        let v = vec![Vec3::zeros(), Vec3::x(), Vec3::y(), Vec3::x(), Vec3::zeros(), Vec3::new(2.0, 0.0, 0.0)];
        let (m, rep) = MeshShape::new(&v, &[[0, 1, 2], [3, 4, 5]], "t").unwrap();
        assert_eq!(rep, MeshReport { merged_vertices: 2, dropped_triangles: 1 });
        assert_eq!(m.triangles().len(), 1);
        assert!(matches!(MeshShape::new(&v, &[[0, 1, 9]], "t"), Err(DemError::Geometry { .. })));
    }
}
