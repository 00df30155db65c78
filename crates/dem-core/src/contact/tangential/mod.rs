//! Tangential force models (SPEC §4). One model today: Mindlin with history, in [`mindlin`].

pub mod mindlin;
