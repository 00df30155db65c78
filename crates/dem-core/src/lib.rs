//! # dem-core
//!
//! The engine of demcal: a Discrete Element Method for spheres with Hertz–Mindlin contacts,
//! rolling resistance, walls and velocity-Verlet integration. SI units, `f64`, z up.
//!
//! ```
//! use dem_core::{Simulation, Material, InteractionParams, NormalModel, RollingSpec, NewParticle, Plane, Vec3};
//! let mut sim = Simulation::new(1e-5, Vec3::new(0.0, 0.0, -9.81)).unwrap();
//! let glass = sim.add_material(Material::new(2500.0, 1e8, 0.25).unwrap());
//! sim.set_interaction(glass, glass, InteractionParams::new(0.9, 0.5, NormalModel::Hertz, false, RollingSpec::None).unwrap()).unwrap();
//! sim.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), glass).unwrap();
//! sim.add_particles(&[NewParticle { position: Vec3::new(0.0, 0.0, 0.01), radius: 0.005, velocity: Vec3::zeros(), angular_velocity: Vec3::zeros() }], glass).unwrap();
//! sim.run(0.01).unwrap();
//! assert!(sim.particles().state.position[0].z < 0.01);
//! ```
//!
//! Layout: [`contact`] holds the laws (normal, tangential, rolling), [`walls`] the boundaries,
//! [`broad_phase`] the neighbour search, [`integrator`] velocity Verlet, [`world`] the
//! simulation that owns the data and runs the pipeline.

#![warn(missing_docs)]

pub mod broad_phase;
pub mod contact;
pub mod energy;
pub mod error;
pub mod integrator;
pub mod interaction;
pub mod material;
pub mod math;
mod neighbors;
pub mod packing;
pub mod particles;
pub mod periodic;
pub mod real;
mod team;
pub mod timestep;
pub mod walls;
pub mod world;

pub use contact::normal::hooke::HookeStiffness;
pub use contact::{NormalModel, RollingSpec};
pub use error::{DemError, Result};
pub use interaction::InteractionParams;
pub use material::{Material, MaterialId};
pub use math::Vec3;
/// The nalgebra version the engine is built on, for downstream crates.
pub use nalgebra;
pub use particles::{NewParticle, ParticleId};
pub use periodic::Periodic;
pub use timestep::DtSuggestion;
pub use walls::{AabbBox, MeshReport, Motion, Plane, Rotate, Translate, WallId, WallShape};
pub use world::{ContactRecord, Partner, Rate, Region, Removed, Simulation, SinkEvent, SizeDistribution, Timings};
