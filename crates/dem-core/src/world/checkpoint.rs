//! Checkpoint and restart: the whole simulation state in one file, so that a run continued from
//! a checkpoint gives the same bits as one that never stopped.
//!
//! Kept: particles (ids, properties, positions, velocities, the forces and torques the next
//! half kick uses), materials, interactions, walls (shape, motion, pose, load), time and step
//! count, the neighbour list (its pair order fixes the order of the force sums), the contacts
//! with their histories, the energy ledger. Not kept: the step's workspace (scratch buffers,
//! caches and the thread pool: a loaded simulation runs on all cores until `set_threads` says
//! otherwise; the bits do not depend on it).
//!
//! Format: the 8 bytes `DEMCALCK`, a little-endian u32 format version, the payload's length
//! (u64) and its CRC-32C (u32), then the payload: the state in postcard's binary serde encoding.
//! Loading verifies the length and the checksum before decoding anything, then checks every
//! invariant of the decoded state ([`super::validate`]): a damaged or foreign file is a
//! [`DemError::Checkpoint`], never a state that runs on wrongly or panics later.
//!
//! Files are written to a temporary name unique to the writer, in the target's folder, and
//! renamed into place, so a crash while saving never leaves a truncated checkpoint under the
//! final name, a user's file is never used as scratch, and two saves to one path at once leave
//! one of them whole.

use super::Simulation;
use crate::error::{DemError, Result};
use std::io::Write;
use std::path::Path;

const MAGIC: &[u8; 8] = b"DEMCALCK";
/// Bumped whenever the serialised layout changes.
const FORMAT: u32 = 14;
/// Magic, format, payload length and checksum.
const HEADER: usize = 8 + 4 + 8 + 4;

/// A temporary name beside `path` that no other writer uses: `.<name>.<pid>.<n>.tmp`, with `n`
/// counting this process's saves.
fn scratch_name(path: &Path) -> std::path::PathBuf {
    static SAVES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = SAVES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "checkpoint".into());
    path.with_file_name(format!(".{name}.{}.{n}.tmp", std::process::id()))
}

fn err(path: &Path, reason: impl std::fmt::Display) -> DemError {
    DemError::Checkpoint { path: path.display().to_string(), reason: reason.to_string() }
}

impl Simulation {
    /// The state as checkpoint bytes (see the module documentation).
    pub fn to_checkpoint_bytes(&self) -> Result<Vec<u8>> {
        let mut out = Vec::with_capacity(64 + self.memory_bytes() / 2);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT.to_le_bytes());
        out.extend_from_slice(&[0u8; 12]); // length and checksum, once the payload is written
        postcard::to_io(self, &mut out).map_err(|e| DemError::Checkpoint { path: "<memory>".into(), reason: e.to_string() })?;
        let len = (out.len() - HEADER) as u64;
        let crc = crc32c::crc32c(&out[HEADER..]);
        out[12..20].copy_from_slice(&len.to_le_bytes());
        out[20..24].copy_from_slice(&crc.to_le_bytes());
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
        if bytes.len() < HEADER {
            return Err(err(what, format!("truncated: {} bytes, shorter than the {HEADER}-byte header", bytes.len())));
        }
        let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
        let crc = u32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes"));
        let payload = &bytes[HEADER..];
        if payload.len() as u64 != len {
            return Err(err(what, format!("truncated or extended: the header says {len} bytes of state, the file holds {}", payload.len())));
        }
        let got = crc32c::crc32c(payload);
        if got != crc {
            return Err(err(what, format!("corrupt: checksum {got:08x} of the state, {crc:08x} recorded")));
        }
        let (mut sim, rest): (Simulation, &[u8]) = postcard::take_from_bytes(payload).map_err(|e| err(what, format!("corrupt: {e}")))?;
        if !rest.is_empty() {
            return Err(err(what, format!("{} unexpected bytes after the state", rest.len())));
        }
        sim.validate().map_err(|why| err(what, format!("invalid state: {why}")))?;
        sim.work.compiled = sim.state.interactions.compile(&sim.state.materials);
        // serde grows vectors by doubling: give the slack back (memory reports, big beds).
        sim.state.list.shrink_to_fit();
        sim.state.pair_contacts.pair.shrink_to_fit();
        sim.state.pair_contacts.history.shrink_to_fit();
        sim.state.pair_forces.shrink_to_fit();
        sim.state.wall_blocks.iter_mut().for_each(|b| b.records.shrink_to_fit());
        Ok(sim)
    }

    /// Writes a checkpoint to `path` (atomically: a temporary file of this writer's, renamed
    /// into place).
    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes = self.to_checkpoint_bytes().map_err(|e| match e {
            DemError::Checkpoint { reason, .. } => err(path, reason),
            other => other,
        })?;
        let tmp = scratch_name(path);
        let write = || -> std::io::Result<()> {
            // create_new: never truncate a file that is not ours.
            let mut f = std::fs::OpenOptions::new().write(true).create_new(true).open(&tmp)?;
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
