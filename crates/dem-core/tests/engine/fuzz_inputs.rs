//! Bounded fuzzing of what the engine reads from files: the STL reader and the checkpoint
//! loader take any bytes without a panic, and what they accept is well formed. A fixed number
//! of cases each from a fixed seed (proptest's default seed is random), so CI time is bounded
//! and a run repeats; the binary cases that a random body rarely hits are tested directly.

use crate::checkpoint_restart::{reseal, small_checkpoint};
use dem_core::walls::stl;
use dem_core::walls::MeshShape;
use dem_core::{DemError, Simulation};
use proptest::prelude::*;
use std::sync::OnceLock;

/// A valid ASCII STL of three facets, as exporters write it.
const ASCII: &str = "solid part\n  facet normal 0 0 1\n    outer loop\n      vertex 0 0 0\n      vertex 1 0 0\n      vertex 0 1 0\n    endloop\n  endfacet\n  facet normal 0 0 1\n    outer loop\n      vertex 1 0 0\n      vertex 1 1 0\n      vertex 0 1 0\n    endloop\n  endfacet\n  facet normal 0 1 0\n    outer loop\n      vertex 0 0 0\n      vertex 0 0 1\n      vertex 1 0 1\n    endloop\n  endfacet\nendsolid part\n";

/// Words an edit may insert: the grammar's own, numbers good and bad.
const WORDS: &[&str] =
    &["solid", "facet", "normal", "outer", "loop", "vertex", "endloop", "endfacet", "endsolid", "0", "1.5", "-2e3", "nan", "inf", "1e400", "x", "\n", " "];

/// What the reader accepted must be whole triangles of finite vertices, and the mesh builder
/// must take it or refuse it without a panic.
fn accepted(r: dem_core::Result<(Vec<dem_core::Vec3>, Vec<[u32; 3]>)>) -> Result<(), TestCaseError> {
    match r {
        Ok((v, t)) => {
            prop_assert!(!t.is_empty() && v.len() == 3 * t.len());
            prop_assert!(v.iter().all(|x| x.iter().all(|c| c.is_finite())));
            let _ = MeshShape::new(&v, &t, "fuzz");
        }
        Err(e) => prop_assert!(matches!(e, DemError::Geometry { .. }), "{e}"),
    }
    Ok(())
}

fn checkpoint() -> &'static Vec<u8> {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| small_checkpoint().1)
}

/// An edit of a byte string: (position as a fraction, kind, payload).
fn edits() -> impl Strategy<Value = Vec<(f64, u8, u8)>> {
    prop::collection::vec((0.0..1.0f64, 0u8..4, any::<u8>()), 1..8)
}

fn apply(bytes: &mut Vec<u8>, edits: &[(f64, u8, u8)]) {
    for &(at, kind, x) in edits {
        if bytes.is_empty() {
            return;
        }
        let k = ((at * bytes.len() as f64) as usize).min(bytes.len() - 1);
        match kind {
            0 => bytes[k] = x,
            1 => bytes[k] ^= 1 << (x % 8),
            2 => {
                bytes.remove(k);
            }
            _ => bytes.truncate(k),
        }
    }
}

#[test]
fn a_binary_stl_with_a_non_finite_vertex_or_no_triangles_is_refused() {
    let file = |count: u32, xs: &[f32]| {
        let mut bytes = vec![0u8; 80];
        bytes.extend_from_slice(&count.to_le_bytes());
        for t in 0..count as usize {
            bytes.extend_from_slice(&[0u8; 12]);
            for k in 0..9 {
                bytes.extend_from_slice(&xs[(9 * t + k) % xs.len()].to_le_bytes());
            }
            bytes.extend_from_slice(&[0u8; 2]);
        }
        bytes
    };
    let good = stl::parse(&file(2, &[0.0, 1.0, 0.5]), "good").unwrap();
    assert_eq!(good.1.len(), 2);
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let e = stl::parse(&file(2, &[0.0, 1.0, 0.5, 0.0, 0.2, 0.1, 0.3, 0.4, 0.6, 0.7, 0.8, bad]), "bad.stl").unwrap_err().to_string();
        assert!(e.contains("bad.stl") && e.contains("triangle 1") && e.contains("not finite"), "{e}");
    }
    let e = stl::parse(&file(0, &[0.0]), "empty.stl").unwrap_err().to_string();
    assert!(e.contains("no triangles"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_d3ca_1000_0001),
        ..ProptestConfig::default()
    })]

    #[test]
    fn stl_reader_takes_any_bytes(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        accepted(stl::parse(&bytes, "fuzz"))?;
    }

    #[test]
    fn stl_reader_takes_a_binary_file_with_any_count_and_body(count in 0u32..40, body in prop::collection::vec(any::<u8>(), 0..2100)) {
        let mut bytes = vec![0u8; 80];
        bytes.extend_from_slice(&count.to_le_bytes());
        bytes.extend_from_slice(&body);
        accepted(stl::parse(&bytes, "fuzz"))?;
    }

    #[test]
    fn stl_reader_takes_any_edit_of_an_ascii_file(edits in prop::collection::vec((0usize..400, 0usize..WORDS.len(), any::<bool>()), 1..6)) {
        let mut words: Vec<String> = ASCII.split_inclusive(char::is_whitespace).map(str::to_string).collect();
        for (at, w, insert) in edits {
            let k = at % words.len();
            if insert { words.insert(k, format!("{} ", WORDS[w])) } else { words.remove(k); }
            if words.is_empty() { break; }
        }
        accepted(stl::parse(words.concat().as_bytes(), "fuzz"))?;
    }

    /// Damaged checkpoints (bytes changed, removed, or the file cut) are refused by the
    /// checksum; forged ones (the checksum made to match) are refused by the validation or
    /// step without a panic.
    #[test]
    fn checkpoint_loader_takes_any_damage(edits in edits(), forge in any::<bool>()) {
        let mut bytes = checkpoint().clone();
        apply(&mut bytes, &edits);
        if forge && bytes.len() > 24 {
            reseal(&mut bytes);
        }
        match Simulation::from_checkpoint_bytes(&bytes, std::path::Path::new("fuzz.demcal")) {
            Err(e) => prop_assert!(matches!(e, DemError::Checkpoint { .. }), "{e}"),
            Ok(mut sim) => {
                prop_assert!(forge || bytes == *checkpoint(), "a damaged checkpoint loaded");
                sim.set_threads(Some(1)).unwrap();
                let _ = sim.step_n(5);
            }
        }
    }
}
