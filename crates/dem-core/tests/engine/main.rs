//! The engine's integration tests, one module per physical check, in one test binary (one link
//! instead of one per file: most of a fresh `cargo test` was linking fifteen binaries).

mod common;

mod checkpoint_restart;
mod chung_ooi_elastic_normal_impact;
mod chung_ooi_oblique_impact;
mod cohesion;
mod contact_report;
mod divergence_keeps_last_good_state;
mod energy_balance;
mod fuzz_inputs;
mod histories_survive_rebuilds;
mod length_scale_invariance;
mod neighbor_skin;
mod periodic_boundaries;
mod restitution_recovered;
mod rolling_resistance_on_plane;
mod sliding_to_rolling_on_plane;
mod soft_impact_on_mesh;
mod spatial_sort;
mod spinning_spheres_no_slip;
mod state_editing;
mod thread_count_determinism;
