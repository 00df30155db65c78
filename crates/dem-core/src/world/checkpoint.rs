//! Checkpoint and restart: the whole simulation state in one file, so that a run continued from
//! a checkpoint gives the same bits as one that never stopped.
//!
//! Kept: particles (ids, properties, positions, velocities, the forces and torques the next
//! half kick uses), materials, interactions, walls (shape, motion, pose, load), time and step
//! count, the neighbour list (its pair order fixes the order of the force sums), the contacts
//! with their histories, the energy ledger. Not kept: scratch buffers and the thread pool (a
//! loaded simulation runs on all cores until `set_threads` says otherwise; the bits do not
//! depend on it).
//!
//! Format: the 8 bytes `DEMCALCK`, a little-endian u32 format version, then the state in
//! postcard's binary serde encoding. Files are written to a temporary name and renamed, so a
//! crash while saving never leaves a truncated checkpoint under the final name.

use super::Simulation;
use crate::error::{DemError, Result};
use std::io::Write;
use std::path::Path;

const MAGIC: &[u8; 8] = b"DEMCALCK";
/// Bumped whenever the serialised layout changes.
const FORMAT: u32 = 10;

fn err(path: &Path, reason: impl std::fmt::Display) -> DemError {
    DemError::Checkpoint { path: path.display().to_string(), reason: reason.to_string() }
}

impl Simulation {
    /// The state as checkpoint bytes (see the module documentation).
    pub fn to_checkpoint_bytes(&self) -> Result<Vec<u8>> {
        let mut out = Vec::with_capacity(64 + self.memory_bytes() / 2);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT.to_le_bytes());
        postcard::to_io(self, &mut out).map_err(|e| DemError::Checkpoint { path: "<memory>".into(), reason: e.to_string() })?;
        Ok(out)
    }

    /// A simulation from checkpoint bytes; `what` names the source in errors.
    pub fn from_checkpoint_bytes(bytes: &[u8], what: &Path) -> Result<Self> {
        if bytes.len() < 12 || &bytes[..8] != MAGIC {
            return Err(err(what, "not a demcal checkpoint (no DEMCALCK header)"));
        }
        let format = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if format != FORMAT {
            return Err(err(what, format!("checkpoint format {format}; this build of demcal reads format {FORMAT}")));
        }
        let (mut sim, rest): (Simulation, &[u8]) = postcard::take_from_bytes(&bytes[12..]).map_err(|e| err(what, format!("corrupt or truncated: {e}")))?;
        if !rest.is_empty() {
            return Err(err(what, format!("{} unexpected bytes after the state", rest.len())));
        }
        sim.compiled = sim.interactions.compile(&sim.materials);
        // serde grows vectors by doubling: give the slack back (memory reports, big beds).
        sim.list.shrink_to_fit();
        sim.pair_contacts.pair.shrink_to_fit();
        sim.pair_contacts.history.shrink_to_fit();
        sim.pair_forces.shrink_to_fit();
        sim.wall_blocks.iter_mut().for_each(|b| b.records.shrink_to_fit());
        Ok(sim)
    }

    /// Writes a checkpoint to `path` (atomically: a temporary file renamed into place).
    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes = self.to_checkpoint_bytes().map_err(|e| match e {
            DemError::Checkpoint { reason, .. } => err(path, reason),
            other => other,
        })?;
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = std::path::PathBuf::from(tmp);
        let write = || -> std::io::Result<()> {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(&bytes)?;
            f.sync_all()?;
            std::fs::rename(&tmp, path)
        };
        write().map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            err(path, e)
        })
    }

    /// Reads a checkpoint written by [`Simulation::save`].
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| err(path, e))?;
        Self::from_checkpoint_bytes(&bytes, path)
    }
}
