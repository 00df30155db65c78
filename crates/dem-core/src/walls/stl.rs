//! STL files (ASCII and binary): read into vertices and triangles, write for round trips.
//!
//! Binary: 80-byte header, little-endian u32 triangle count, then per triangle a normal and
//! three vertices (12 f32) and a u16 attribute. ASCII: `solid … facet normal … outer loop
//! vertex x y z (×3) endloop endfacet … endsolid`. A file is binary when its size matches
//! 84 + 50·count, else it is parsed as ASCII. Vertices come out unshared (three per triangle);
//! the mesh builder merges them.

use crate::error::{DemError, Result};
use crate::math::Vec3;
use std::path::Path;

/// Reads an STL file.
pub fn read(path: &Path) -> Result<(Vec<Vec3>, Vec<[u32; 3]>)> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| DemError::geometry(&name, format!("cannot read: {e}")))?;
    if bytes.len() >= 84 {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if bytes.len() == 84 + 50 * count {
            return Ok(binary(&bytes[84..], count));
        }
    }
    let text =
        std::str::from_utf8(&bytes).map_err(|_| DemError::geometry(&name, "neither a binary STL (size does not match its triangle count) nor ASCII text"))?;
    ascii(text).map_err(|reason| DemError::geometry(&name, reason))
}

fn binary(body: &[u8], count: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let f = |o: usize| f32::from_le_bytes([body[o], body[o + 1], body[o + 2], body[o + 3]]) as f64;
    let mut v = Vec::with_capacity(3 * count);
    for t in 0..count {
        let base = 50 * t + 12;
        for k in 0..3 {
            let o = base + 12 * k;
            v.push(Vec3::new(f(o), f(o + 4), f(o + 8)));
        }
    }
    let tris = (0..count as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
    (v, tris)
}

fn ascii(text: &str) -> std::result::Result<(Vec<Vec3>, Vec<[u32; 3]>), String> {
    let mut words = text.split_whitespace();
    if words.next().map(|w| w.to_ascii_lowercase()) != Some("solid".into()) {
        return Err("not an STL file: ASCII STL starts with 'solid'".into());
    }
    let mut v = Vec::new();
    while let Some(w) = words.next() {
        if w.eq_ignore_ascii_case("vertex") {
            let mut c = [0.0; 3];
            for x in &mut c {
                let tok = words.next().ok_or("file ends inside a vertex")?;
                *x = tok.parse::<f64>().map_err(|_| format!("bad vertex coordinate '{tok}' after {} vertices", v.len()))?;
            }
            v.push(Vec3::new(c[0], c[1], c[2]));
        }
    }
    if v.is_empty() || v.len() % 3 != 0 {
        return Err(format!("{} vertices: not a whole number of triangles", v.len()));
    }
    let tris = (0..(v.len() / 3) as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
    Ok((v, tris))
}

/// Writes a binary (or ASCII) STL file.
pub fn write(path: &Path, vertices: &[Vec3], triangles: &[[u32; 3]], binary_format: bool) -> Result<()> {
    let name = path.display().to_string();
    let normal = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        let n = (b - a).cross(&(c - a));
        if n.norm() > 0.0 {
            n.normalize()
        } else {
            n
        }
    };
    let out = if binary_format {
        let mut o = vec![0u8; 80];
        o[..16].copy_from_slice(b"demcal STL mesh ");
        o.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
        for t in triangles {
            for x in std::iter::once(normal(t)).chain(t.iter().map(|&i| vertices[i as usize])) {
                for c in x.iter() {
                    o.extend_from_slice(&(*c as f32).to_le_bytes());
                }
            }
            o.extend_from_slice(&[0, 0]);
        }
        o
    } else {
        let mut s = String::from("solid demcal\n");
        for t in triangles {
            let n = normal(t);
            s += &format!("  facet normal {:e} {:e} {:e}\n    outer loop\n", n.x, n.y, n.z);
            for &i in t {
                let v = vertices[i as usize];
                s += &format!("      vertex {:e} {:e} {:e}\n", v.x, v.y, v.z);
            }
            s += "    endloop\n  endfacet\n";
        }
        s += "endsolid demcal\n";
        s.into_bytes()
    };
    std::fs::write(path, out).map_err(|e| DemError::geometry(&name, format!("cannot write: {e}")))
}
