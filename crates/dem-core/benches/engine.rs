//! Criterion benchmarks: the broad phase on a polydisperse cloud, and one step of a dense bed
//! for every rolling model. `cargo bench -p dem-core`; prints the memory per particle too.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dem_core::broad_phase::CellList;
use dem_core::contact::rolling::{ParamValue, RollingSpec, REGISTRY};
use dem_core::{AabbBox, InteractionParams, Material, Motion, NewParticle, NormalModel, Simulation, Vec3};
use std::hint::black_box;

/// A deterministic pseudo-random stream in [0, 1).
fn stream(mut s: u64) -> impl FnMut() -> f64 {
    move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn broad_phase(c: &mut Criterion) {
    let mut g = c.benchmark_group("broad_phase");
    for &n in &[10_000usize, 32_000] {
        // Diameters 2–6 mm (ratio 3) at a solid fraction of about 0.5.
        let mut rnd = stream(7);
        let rad: Vec<f64> = (0..n).map(|_| 0.001 + 0.002 * rnd()).collect();
        let vol: f64 = rad.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r).sum();
        let edge = (vol / 0.5).cbrt();
        let pos: Vec<Vec3> = (0..n).map(|_| Vec3::new(rnd(), rnd(), rnd()) * edge).collect();
        let mut cells = CellList::default();
        let mut out = Vec::new();
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("verlet_list_skin_0.2rmin", n), &n, |b, _| {
            b.iter(|| {
                cells.pairs_within(black_box(&pos), &rad, 0.0002, &mut out).unwrap();
                black_box(out.len())
            })
        });
    }
    g.finish();
}

/// A bed of 8,000 spheres of 14 mm on a jittered cubic lattice at 0.99 d: every neighbour touches.
fn dense_bed(spec: RollingSpec) -> Simulation {
    let d = 0.014;
    let a = 0.99 * d;
    let side = 20;
    let mut sim = Simulation::new(1e-5, Vec3::new(0.0, 0.0, -9.81)).unwrap();
    sim.set_threads(Some(1)).unwrap();
    let m = sim.add_material(Material::new(7860.0, 5e6, 0.25).unwrap());
    sim.set_interaction(m, m, InteractionParams::new(0.75, 0.75, NormalModel::Hertz, false, spec).unwrap()).unwrap();
    let hi = Vec3::repeat(side as f64 * a);
    sim.add_box(AabbBox::new(Vec3::zeros(), hi, true).unwrap(), m, Motion::default()).unwrap();
    let mut rnd = stream(3);
    let mut new = Vec::new();
    for k in 0..side * side * side {
        let (i, j, l) = (k % side, (k / side) % side, k / (side * side));
        let x = Vec3::new(i as f64 + 0.5, j as f64 + 0.5, l as f64 + 0.5) * a + Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.002 * d;
        let w = Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 2.0;
        new.push(NewParticle { position: x, radius: 0.5 * d, velocity: Vec3::zeros(), angular_velocity: w });
    }
    sim.add_particles(&new, m).unwrap();
    sim.step_n(20).unwrap();
    sim
}

fn step_per_model(c: &mut Criterion) {
    let mut g = c.benchmark_group("dense_bed_step");
    g.sample_size(20);
    let mut specs = vec![("none".to_string(), RollingSpec::None)];
    for entry in REGISTRY.iter().filter(|e| e.key != "none") {
        let spec = RollingSpec::build(entry.key, &[("mu_r".to_string(), ParamValue::Number(0.05))]).expect("registry model");
        specs.push((entry.key.to_string(), spec));
    }
    for (key, spec) in specs {
        let mut sim = dense_bed(spec);
        let n = sim.particles().len();
        println!("{key}: {} contacts, {:.0} bytes per particle", sim.n_contacts(), sim.memory_bytes() as f64 / n as f64);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(BenchmarkId::new("8000_spheres", &key), |b| b.iter(|| sim.step().unwrap()));
    }
    g.finish();
}

criterion_group!(benches, broad_phase, step_per_model);
criterion_main!(benches);
