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
    parse(&bytes, &name)
}

/// Parses the bytes of an STL file (binary or ASCII); `name` names the source in errors.
pub fn parse(bytes: &[u8], name: &str) -> Result<(Vec<Vec3>, Vec<[u32; 3]>)> {
    if bytes.len() >= 84 {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if bytes.len() == 84 + 50 * count {
            return binary(&bytes[84..], count).map_err(|reason| DemError::geometry(name, reason));
        }
    }
    let text =
        std::str::from_utf8(bytes).map_err(|_| DemError::geometry(name, "neither a binary STL (size does not match its triangle count) nor ASCII text"))?;
    ascii(text).map_err(|reason| DemError::geometry(name, reason))
}

/// The triangles of a binary STL's body; refuses an empty one and a vertex that is not finite
/// (a NaN or an infinity in the file), naming its triangle.
fn binary(body: &[u8], count: usize) -> std::result::Result<(Vec<Vec3>, Vec<[u32; 3]>), String> {
    if count == 0 {
        return Err("a binary STL with no triangles".into());
    }
    let f = |o: usize| f32::from_le_bytes([body[o], body[o + 1], body[o + 2], body[o + 3]]) as f64;
    let mut v = Vec::with_capacity(3 * count);
    for t in 0..count {
        let base = 50 * t + 12;
        for k in 0..3 {
            let o = base + 12 * k;
            let x = Vec3::new(f(o), f(o + 4), f(o + 8));
            if !x.iter().all(|c| c.is_finite()) {
                return Err(format!("binary triangle {t}: vertex {k} is ({}, {}, {}), not finite", x.x, x.y, x.z));
            }
            v.push(x);
        }
    }
    let tris = (0..count as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
    Ok((v, tris))
}

/// The words of an ASCII STL with their line numbers, read one grammar step at a time; every
/// complaint names the line.
struct Words<'a> {
    words: Vec<(usize, &'a str)>,
    at: usize,
}

impl<'a> Words<'a> {
    fn new(text: &'a str) -> Self {
        let words = text.lines().enumerate().flat_map(|(k, line)| line.split_whitespace().map(move |w| (k + 1, w))).collect();
        Words { words, at: 0 }
    }

    fn line(&self) -> usize {
        self.words.get(self.at).or(self.words.last()).map_or(1, |w| w.0)
    }

    fn peek(&self) -> Option<&'a str> {
        self.words.get(self.at).map(|w| w.1)
    }

    /// The next word, which must be `want` (case-insensitive).
    fn expect(&mut self, want: &str, inside: &str) -> std::result::Result<(), String> {
        match self.words.get(self.at) {
            Some(&(_, w)) if w.eq_ignore_ascii_case(want) => {
                self.at += 1;
                Ok(())
            }
            Some(&(line, w)) => Err(format!("line {line}: expected '{want}' {inside}, found '{w}'")),
            None => Err(format!("the file ends at line {} {inside}, before '{want}': it is truncated", self.line())),
        }
    }

    fn number(&mut self, what: &str) -> std::result::Result<f64, String> {
        match self.words.get(self.at) {
            Some(&(line, w)) => {
                self.at += 1;
                w.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| format!("line {line}: bad {what} '{w}' (a finite number is needed)"))
            }
            None => Err(format!("the file ends at line {} inside a {what}: it is truncated", self.line())),
        }
    }

    /// Skips the rest of the current word's line (a solid's name).
    fn skip_line(&mut self) {
        if let Some(&(line, _)) = self.words.get(self.at.saturating_sub(1)) {
            while self.words.get(self.at).is_some_and(|w| w.0 == line) {
                self.at += 1;
            }
        }
    }
}

/// Parses ASCII STL strictly: `solid name`, then facets of `facet normal nx ny nz / outer loop
/// / vertex x y z (×3) / endloop / endfacet`, then `endsolid`; several solids may follow each
/// other. A file cut anywhere (no `endsolid`, a facet unfinished) or a malformed line is
/// refused, naming the line.
fn ascii(text: &str) -> std::result::Result<(Vec<Vec3>, Vec<[u32; 3]>), String> {
    let mut w = Words::new(text);
    if !w.peek().is_some_and(|x| x.eq_ignore_ascii_case("solid")) {
        return Err("not an STL file: ASCII STL starts with 'solid'".into());
    }
    let mut v = Vec::new();
    while w.peek().is_some() {
        w.expect("solid", "at the start of a solid")?;
        w.skip_line();
        loop {
            match w.peek() {
                Some(x) if x.eq_ignore_ascii_case("endsolid") => {
                    w.at += 1;
                    w.skip_line();
                    break;
                }
                Some(_) => {
                    let inside = format!("in facet {}", v.len() / 3 + 1);
                    w.expect("facet", "(a facet or endsolid)")?;
                    w.expect("normal", &inside)?;
                    for _ in 0..3 {
                        w.number("normal component")?;
                    }
                    w.expect("outer", &inside)?;
                    w.expect("loop", &inside)?;
                    for _ in 0..3 {
                        w.expect("vertex", &inside)?;
                        let c = [w.number("vertex coordinate")?, w.number("vertex coordinate")?, w.number("vertex coordinate")?];
                        v.push(Vec3::new(c[0], c[1], c[2]));
                    }
                    w.expect("endloop", &inside)?;
                    w.expect("endfacet", &inside)?;
                }
                None => return Err(format!("the file ends at line {} without 'endsolid': it is truncated", w.line())),
            }
        }
    }
    if v.is_empty() {
        return Err("no facets".into());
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Two facets as `write` lays them out, with a solid name of several words.
    fn two_facets() -> String {
        let mut s = String::from("solid chute plate 2\n");
        for z in ["0", "1e-2"] {
            s += &format!("  facet normal 0 0 1\n    outer loop\n      vertex 0 0 {z}\n      vertex 1 0 {z}\n      vertex 0 1 {z}\n    endloop\n  endfacet\n");
        }
        s + "endsolid chute plate 2\n"
    }

    #[test]
    fn a_whole_file_reads_and_several_solids_follow_each_other() {
        let (v, t) = ascii(&two_facets()).unwrap();
        assert_eq!((v.len(), t.len()), (6, 2));
        assert_eq!(v[5], Vec3::new(0.0, 1.0, 1e-2));
        let (v, _) = ascii(&(two_facets() + &two_facets())).unwrap();
        assert_eq!(v.len(), 12);
    }

    /// A file cut at any byte before its final `endsolid` is refused (never read with fewer
    /// facets), saying it is truncated or naming the line where it stops making sense.
    #[test]
    fn a_file_cut_anywhere_is_refused() {
        let full = two_facets();
        let end = full.rfind("endsolid").unwrap() + "endsolid".len();
        for cut in 0..full.len() {
            let got = ascii(&full[..cut]);
            if cut < end {
                let e = got.expect_err(&format!("cut at byte {cut} of {} was read", full.len()));
                assert!(e.contains("truncated") || e.contains("line ") || e.contains("starts with 'solid'"), "cut {cut}: {e}");
            } else {
                assert_eq!(got.unwrap().0.len(), 6, "cut {cut}");
            }
        }
    }

    #[test]
    fn malformed_lines_are_named() {
        let bad = two_facets().replace("vertex 1 0 1e-2", "vertex 1 0 x");
        assert_eq!(ascii(&bad).unwrap_err(), "line 12: bad vertex coordinate 'x' (a finite number is needed)");
        let bad = two_facets().replacen("endloop", "endlop", 1);
        assert!(ascii(&bad).unwrap_err().starts_with("line 7: expected 'endloop' in facet 1, found 'endlop'"));
        let bad = two_facets().replacen("      vertex 0 1 0\n", "", 1);
        assert!(ascii(&bad).unwrap_err().starts_with("line 6: expected 'vertex' in facet 1, found 'endloop'"));
        let bad = two_facets().replace("vertex 0 0 0", "vertex 0 0 nan");
        assert!(ascii(&bad).unwrap_err().contains("a finite number"));
    }

    #[test]
    fn a_binary_count_that_disagrees_with_the_size_is_refused() {
        let dir = std::env::temp_dir().join(format!("demcal-stl-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("plate.stl");
        let v = [Vec3::zeros(), Vec3::x(), Vec3::y()];
        write(&path, &v, &[[0, 1, 2]], true).unwrap();
        assert_eq!(read(&path).unwrap().1.len(), 1);
        let mut bytes = std::fs::read(&path).unwrap();
        bytes.truncate(bytes.len() - 7);
        std::fs::write(&path, &bytes).unwrap();
        let e = read(&path).unwrap_err().to_string();
        assert!(e.contains("size does not match its triangle count"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
