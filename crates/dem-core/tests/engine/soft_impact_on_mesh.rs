//! A soft sphere driven through a mesh face comes back, as from a plane.
//!
//! The seed's pellets are soft (E = 0.24 MPa): a 10 mm pellet hitting a rigid floor at 2.9 m/s
//! is pressed in by a whole radius (Hertz: δ_max = (15 m v² / (16 E* √R))^(2/5)), so its centre
//! crosses the face. A plane is one-sided and pushes it back; a mesh face has two sides, and the
//! draw-down lost pellets through the lower box's floor to the second side (they then fell for
//! ever and grew the neighbour grid with them). The mesh contact keeps the side it came from.
//! Checked: a 10 mm sphere at 4 m/s, obliquely, onto a two-triangle floor moves exactly as on
//! the plane z = 0 (to 1e-9), its centre does cross the face, and it bounces back up.

use dem_core::{InteractionParams, Material, NewParticle, NormalModel, Plane, RollingSpec, Simulation, Vec3};

fn drop(mesh: bool) -> (f64, Vec3, Vec3) {
    let dt = 1e-5;
    let mut sim = Simulation::new(dt, Vec3::new(0.0, 0.0, -9.81)).unwrap();
    let pellet = sim.add_material(Material::new(7860.0, 0.24e6, 0.25).unwrap());
    let steel = sim.add_material(Material::new(7850.0, f64::INFINITY, 0.3).unwrap());
    let law = InteractionParams::new(0.75, 0.5, NormalModel::Hertz, false, RollingSpec::None).unwrap();
    sim.set_interaction(pellet, steel, law).unwrap();
    sim.set_interaction(pellet, pellet, law).unwrap();
    if mesh {
        let v = [Vec3::new(-0.1, -0.1, 0.0), Vec3::new(0.1, -0.1, 0.0), Vec3::new(0.1, 0.1, 0.0), Vec3::new(-0.1, 0.1, 0.0)];
        sim.add_mesh(&v, &[[0, 1, 2], [0, 2, 3]], steel, Default::default(), "floor").unwrap();
    } else {
        sim.add_plane(Plane::new(Vec3::zeros(), Vec3::z()).unwrap(), steel).unwrap();
    }
    let r = 0.005;
    let start = NewParticle { position: Vec3::new(0.013, 0.021, r + 2e-5), radius: r, velocity: Vec3::new(0.3, 0.1, -4.0), angular_velocity: Vec3::zeros() };
    sim.add_particles(&[start], pellet).unwrap();
    let mut lowest = f64::INFINITY;
    for _ in 0..3000 {
        sim.step().unwrap();
        lowest = lowest.min(sim.particles().state.position[0].z);
    }
    let s = &sim.particles().state;
    (lowest, s.position[0], s.velocity[0])
}

#[test]
fn a_soft_sphere_pressed_through_a_mesh_face_comes_back_as_from_a_plane() {
    let (low_plane, x_plane, v_plane) = drop(false);
    let (low_mesh, x_mesh, v_mesh) = drop(true);
    assert!(low_plane < 0.0 && low_mesh < 0.0, "the centre crosses the face: lowest {low_plane}, {low_mesh}");
    assert!(x_mesh.z > 0.0 && v_mesh.z > 0.0, "bounced back up: z {}, v_z {}", x_mesh.z, v_mesh.z);
    assert!((x_mesh - x_plane).norm() < 1e-9 * x_plane.norm(), "{x_mesh:?} against {x_plane:?}");
    assert!((v_mesh - v_plane).norm() < 1e-9 * v_plane.norm(), "{v_mesh:?} against {v_plane:?}");
}
