//! The simulation: data sets, the force pipeline and the integrator loop.

use crate::broad_phase::CellList;
use crate::contact::rolling::{self, AnyRolling, Bodies, NoRolling, RollingKind, RollingModel};
use crate::contact::{self, ContactForces, ContactHistory, ContactInput, PairParams};
use crate::error::{positive, DemError, Result};
use crate::integrator;
use crate::interaction::{CompiledInteractions, InteractionParams, InteractionTable};
use crate::material::{Material, MaterialId, MaterialSet};
use crate::math::Vec3;
use crate::particles::{NewParticle, ParticleId, ParticleSet, ParticleState};
use crate::timestep::{suggest_dt, DtSuggestion};
use crate::walls::{AabbBox, MeshReport, MeshShape, Motion, Plane, Wall, WallId, WallShape};
use rayon::prelude::*;
use rustc_hash::FxHashMap as HashMap;
use std::sync::Arc;

/// The other side of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Partner {
    /// Another particle.
    Particle(ParticleId),
    /// A wall, and which of the particle's contacts with it (0 for planes; the face for boxes;
    /// matched by normal direction for meshes).
    Wall(WallId, u8),
}

/// Key of a contact's history: the particle with the smaller id first, then its partner.
pub type ContactKey = (ParticleId, Partner);

/// One active contact as seen in the last force evaluation. Forces act on particle `i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRecord {
    /// The particle the forces act on (the smaller id for particle pairs).
    pub i: ParticleId,
    /// Its partner (receives the opposite force).
    pub j: Partner,
    /// Overlap δ, m.
    pub overlap: f64,
    /// Unit normal from j to i.
    pub normal: Vec3,
    /// Contact point x_c, m.
    pub point: Vec3,
    /// Forces and torques.
    pub forces: ContactForces,
    /// History after this evaluation.
    pub history: ContactHistory,
    idx_i: u32,
    idx_j: u32,
}

/// A discrete element simulation of spheres.
#[derive(Debug, Default)]
pub struct Simulation {
    dt: f64,
    gravity: Vec3,
    time: f64,
    steps: u64,
    materials: MaterialSet,
    interactions: InteractionTable,
    compiled: CompiledInteractions,
    particles: ParticleSet,
    next: ParticleState,
    walls: Vec<Wall>,
    histories: HashMap<ContactKey, ContactHistory>,
    contacts: Vec<ContactRecord>,
    next_contacts: Vec<ContactRecord>,
    cells: CellList,
    /// Verlet list: pairs closer than R_a + R_b + skin when it was built.
    pairs: Vec<(u32, u32)>,
    /// Positions when the Verlet list was built (empty: rebuild).
    list_positions: Vec<Vec3>,
    ready: bool,
    rolling_kind: Option<RollingKind>,
    warnings: Vec<String>,
    pool: Option<Arc<rayon::ThreadPool>>,
}

fn finite3(name: &str, v: &Vec3) -> Result<()> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(DemError::param(name, format!("[{}, {}, {}]", v.x, v.y, v.z), "must be finite"))
    }
}

impl Simulation {
    /// A new, empty simulation with time step `dt` (s) and gravity (m/s²).
    pub fn new(dt: f64, gravity: Vec3) -> Result<Self> {
        positive("dt", dt)?;
        finite3("gravity", &gravity)?;
        Ok(Simulation { dt, gravity, ..Default::default() })
    }

    /// Runs the force loops on a pool of `threads` threads (`None`: rayon's global pool, all
    /// cores). Results are bit-identical for any thread count.
    pub fn set_threads(&mut self, threads: Option<usize>) -> Result<()> {
        self.pool = match threads {
            None => None,
            Some(0) => return Err(DemError::param("threads", 0, "must be >= 1 (or None for all cores)")),
            Some(n) => Some(Arc::new(
                rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| DemError::param("threads", n, e.to_string()))?,
            )),
        };
        Ok(())
    }

    /// Number of threads the force loops run on.
    pub fn threads(&self) -> usize {
        self.pool.as_ref().map_or_else(rayon::current_num_threads, |p| p.current_num_threads())
    }

    /// Adds a material and returns its id.
    pub fn add_material(&mut self, m: Material) -> MaterialId {
        self.ready = false;
        self.materials.insert(m)
    }

    /// Sets the interaction of two materials (order does not matter).
    pub fn set_interaction(&mut self, a: MaterialId, b: MaterialId, p: InteractionParams) -> Result<()> {
        self.materials.get(a, "m1")?;
        self.materials.get(b, "m2")?;
        self.interactions.set(a, b, p);
        self.ready = false;
        Ok(())
    }

    /// Adds spheres of one material; all are checked before any is added.
    pub fn add_particles(&mut self, new: &[NewParticle], material: MaterialId) -> Result<Vec<ParticleId>> {
        self.list_positions.clear();
        let mat = *self.materials.get(material, "material")?;
        if mat.is_rigid() {
            return Err(DemError::param("material", material.0, "is rigid (youngs_modulus = inf); rigid materials are for walls only"));
        }
        for p in new {
            positive("radius", p.radius)?;
            finite3("positions", &p.position)?;
            finite3("velocities", &p.velocity)?;
            finite3("angular_velocities", &p.angular_velocity)?;
        }
        self.ready = false;
        Ok(new.iter().map(|p| self.particles.push(p, mat.density, material)).collect())
    }

    /// Adds a wall of any shape with a prescribed motion.
    pub fn add_wall(&mut self, shape: WallShape, material: MaterialId, motion: Motion) -> Result<WallId> {
        self.materials.get(material, "material")?;
        self.walls.push(Wall::new(shape, material, motion));
        self.ready = false;
        Ok(WallId(self.walls.len() as u32 - 1))
    }

    /// Adds an infinite plane wall.
    pub fn add_plane(&mut self, plane: Plane, material: MaterialId) -> Result<WallId> {
        self.add_wall(WallShape::Plane(plane), material, Motion::default())
    }

    /// Adds an axis-aligned box wall.
    pub fn add_box(&mut self, b: AabbBox, material: MaterialId, motion: Motion) -> Result<WallId> {
        self.add_wall(WallShape::Box(b), material, motion)
    }

    /// Adds a triangle-mesh wall; returns its id and what the mesh builder merged or dropped.
    pub fn add_mesh(&mut self, vertices: &[Vec3], triangles: &[[u32; 3]], material: MaterialId, motion: Motion, what: &str) -> Result<(WallId, MeshReport)> {
        self.materials.get(material, "material")?;
        let (mesh, report) = MeshShape::new(vertices, triangles, what)?;
        Ok((self.add_wall(WallShape::Mesh(mesh), material, motion)?, report))
    }

    /// Replaces the prescribed motion of wall `w` (from the current time on; its pose is kept).
    pub fn set_wall_motion(&mut self, w: WallId, motion: Motion) -> Result<()> {
        self.wall(w)?;
        self.walls[w.0 as usize].motion = motion;
        Ok(())
    }

    /// Force the particles exert on wall `w` in the last evaluation, N.
    pub fn wall_force(&self, w: WallId) -> Result<Vec3> {
        Ok(self.wall(w)?.force)
    }

    /// Torque of those forces about `about`, N·m.
    pub fn wall_torque(&self, w: WallId, about: Vec3) -> Result<Vec3> {
        let wall = self.wall(w)?;
        Ok(wall.torque - about.cross(&wall.force))
    }

    /// The wall with this id, or a parameter error.
    pub fn wall(&self, w: WallId) -> Result<&Wall> {
        self.walls.get(w.0 as usize).ok_or_else(|| DemError::param("wall_id", w.0, format!("unknown wall (have {})", self.walls.len())))
    }

    /// Time step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Gravity, m/s².
    pub fn gravity(&self) -> Vec3 {
        self.gravity
    }
    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Steps completed.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// The particles and their state.
    pub fn particles(&self) -> &ParticleSet {
        &self.particles
    }
    /// The materials.
    pub fn materials(&self) -> &MaterialSet {
        &self.materials
    }
    /// The interaction table.
    pub fn interactions(&self) -> &InteractionTable {
        &self.interactions
    }
    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }
    /// Contacts of the last force evaluation.
    pub fn contacts(&self) -> &[ContactRecord] {
        &self.contacts
    }
    /// Warnings raised since the last call (e.g. an unsafe time step); drains them.
    pub fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }

    /// Time-step criteria at an impact velocity `v_impact` (m/s).
    pub fn suggest_dt(&self, v_impact: f64) -> Result<DtSuggestion> {
        suggest_dt(self, v_impact)
    }

    /// Checks that every material pair that can meet has an interaction, compiles the table,
    /// warns about the step, and evaluates the forces of the current state.
    fn prepare(&mut self) -> Result<()> {
        if self.ready {
            return Ok(());
        }
        let mut used: Vec<MaterialId> = self.particles.material.clone();
        used.sort_unstable();
        used.dedup();
        let mut wall_mats: Vec<MaterialId> = self.walls.iter().map(|w| w.material).collect();
        wall_mats.sort_unstable();
        wall_mats.dedup();
        self.compiled = self.interactions.compile(&self.materials);
        // A pair of particles of one material can only meet if there are two of them.
        let count = |m: MaterialId| self.particles.material.iter().filter(|&&x| x == m).count();
        let mut kind: Option<RollingKind> = None;
        for (k, &a) in used.iter().enumerate() {
            let self_pair = (count(a) > 1).then_some(&a);
            for &b in self_pair.into_iter().chain(&used[k + 1..]).chain(&wall_mats) {
                let Some(p) = self.compiled.get(a, b) else {
                    return Err(DemError::param(
                        "interaction",
                        format!("({}, {})", a.0, b.0),
                        "no interaction set for these materials: call set_interaction",
                    ));
                };
                kind = match kind {
                    None => Some(p.rolling.kind()),
                    Some(k) if k == p.rolling.kind() => Some(k),
                    Some(_) => Some(RollingKind::Mixed),
                };
            }
        }
        self.rolling_kind = kind;
        if !self.particles.is_empty() {
            let vmax = self.particles.state.velocity.iter().map(|v| v.norm()).fold(0.0, f64::max);
            if let Ok(s) = suggest_dt(self, (2.0 * vmax).clamp(1.0, f64::MAX)) {
                self.warnings.extend(s.warning(self.dt));
            }
        }
        let mut state = std::mem::take(&mut self.particles.state);
        let result = self.evaluate_forces(&mut state, 0.0);
        self.particles.state = state;
        result?;
        std::mem::swap(&mut self.contacts, &mut self.next_contacts);
        self.commit_contacts();
        self.ready = true;
        Ok(())
    }

    fn commit_contacts(&mut self) {
        self.histories.clear();
        self.histories.extend(self.contacts.iter().map(|c| ((c.i, c.j), c.history)));
        for w in &mut self.walls {
            w.force = Vec3::zeros();
            w.torque = Vec3::zeros();
        }
        for c in &self.contacts {
            if let Partner::Wall(w, _) = c.j {
                let f = -c.forces.force();
                let wall = &mut self.walls[w.0 as usize];
                wall.force += f;
                wall.torque += c.point.cross(&f);
            }
        }
    }

    /// Computes the contact list and total forces of `state`, advancing the springs by
    /// `spring_dt`. Writes `state.force`/`torque` and `self.next_contacts`; the current contacts
    /// and histories are read only.
    fn evaluate_forces(&mut self, state: &mut ParticleState, spring_dt: f64) -> Result<()> {
        let mut records = std::mem::take(&mut self.next_contacts);
        let time = self.time + spring_dt;
        let Simulation { pool, cells, pairs, list_positions, particles, compiled, histories, walls, rolling_kind, .. } = self;
        in_pool(pool, || {
            // Rebuild the Verlet list once some particle has moved more than half the skin
            // (skin = 0.2 of the smallest radius), so no pair can start to overlap unseen.
            let rmin = particles.radius.iter().copied().fold(f64::INFINITY, f64::min);
            let skin = 0.2 * rmin;
            let half2 = 0.25 * skin * skin;
            let stale = list_positions.len() != state.position.len()
                || state.position.par_iter().zip(list_positions.par_iter()).any(|(x, x0)| (x - x0).norm_squared() > half2);
            if stale {
                cells.pairs_within(&state.position, &particles.radius, skin, pairs);
                list_positions.clear();
                list_positions.extend_from_slice(&state.position);
            }
            let ctx = ForceContext { parts: particles, state, params: compiled, hist: histories, walls, dt: spring_dt, time };
            // The rolling model is picked here, once; the loops below are generic over it.
            match rolling_kind.unwrap_or(RollingKind::None) {
                RollingKind::None => ctx.collect::<NoRolling>(pairs, &mut records),
                RollingKind::A => ctx.collect::<rolling::type_a::TypeA>(pairs, &mut records),
                RollingKind::B => ctx.collect::<rolling::type_b::TypeB>(pairs, &mut records),
                RollingKind::C => ctx.collect::<rolling::type_c::TypeC>(pairs, &mut records),
                RollingKind::CModified => ctx.collect::<rolling::type_c_modified::TypeCModified>(pairs, &mut records),
                RollingKind::D => ctx.collect::<rolling::type_d::TypeD>(pairs, &mut records),
                RollingKind::E => ctx.collect::<rolling::type_e::TypeE>(pairs, &mut records),
                RollingKind::F => ctx.collect::<rolling::type_f::TypeF>(pairs, &mut records),
                RollingKind::Mixed => ctx.collect::<AnyRolling>(pairs, &mut records),
            }
        });
        let parts = &self.particles;
        for k in 0..parts.len() {
            state.force[k] = self.gravity * parts.mass[k];
            state.torque[k] = Vec3::zeros();
        }
        for c in &records {
            let (a, b) = (c.idx_i as usize, c.idx_j as usize);
            let f = c.forces.force();
            state.force[a] += f;
            state.torque[a] += c.forces.torque_i;
            if let Partner::Particle(_) = c.j {
                state.force[b] -= f;
                state.torque[b] += c.forces.torque_j;
            }
        }
        self.next_contacts = records;
        Ok(())
    }

    /// Advances one step of velocity Verlet. On divergence the state, histories and contacts
    /// stay those of the start of the step.
    pub fn step(&mut self) -> Result<()> {
        self.prepare()?;
        let dt = self.dt;
        let mut next = std::mem::take(&mut self.next);
        integrator::first_half(&self.particles, &mut next, dt);
        // Walls move to their poses at t + dt; kept to restore if the step fails.
        let poses: Vec<_> = self.walls.iter().map(|w| w.pose).collect();
        for w in self.walls.iter_mut().filter(|w| !w.motion.is_static()) {
            w.pose = w.motion.advance(&w.pose, self.time, dt);
        }
        // Positions are checked before the neighbour search sees them, velocities after the kick.
        let mut bad = integrator::first_non_finite(&next);
        if bad.is_none() {
            self.evaluate_forces(&mut next, dt)?;
            integrator::second_half(&self.particles, &mut next, dt);
            bad = integrator::first_non_finite(&next);
        }
        if let Some((k, quantity)) = bad {
            self.next = next;
            for (w, p) in self.walls.iter_mut().zip(poses) {
                w.pose = p;
            }
            return Err(DemError::Diverged { step: self.steps, time: self.time, particle: self.particles.id[k].0, quantity: quantity.into() });
        }
        std::mem::swap(&mut self.particles.state, &mut next);
        self.next = next;
        std::mem::swap(&mut self.contacts, &mut self.next_contacts);
        self.commit_contacts();
        self.steps += 1;
        self.time += dt;
        Ok(())
    }

    /// Runs `n` steps, stopping at the first error.
    pub fn step_n(&mut self, n: u64) -> Result<()> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Number of steps that `duration` (s) takes, rounded to the nearest step.
    pub fn steps_for(&self, duration: f64) -> Result<u64> {
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(DemError::param("duration", duration, "must be finite and >= 0"));
        }
        Ok((duration / self.dt).round() as u64)
    }

    /// Runs for `duration` seconds (rounded to whole steps).
    pub fn run(&mut self, duration: f64) -> Result<()> {
        let n = self.steps_for(duration)?;
        self.step_n(n)
    }
}

/// Runs `f` on `pool`, or on rayon's global pool.
fn in_pool<R: Send>(pool: &Option<Arc<rayon::ThreadPool>>, f: impl FnOnce() -> R + Send) -> R {
    match pool {
        Some(p) => p.install(f),
        None => f(),
    }
}

/// Read-only view the parallel force loop works on.
struct ForceContext<'a> {
    parts: &'a ParticleSet,
    state: &'a ParticleState,
    params: &'a CompiledInteractions,
    hist: &'a HashMap<ContactKey, ContactHistory>,
    walls: &'a [Wall],
    dt: f64,
    /// Time of the state being evaluated, s (for wall velocities).
    time: f64,
}

impl ForceContext<'_> {
    /// All contacts of the current state with rolling model `R`, into `records`: pairs in
    /// neighbour-list order, then wall contacts by particle and wall.
    fn collect<R: RollingModel>(&self, pairs: &[(u32, u32)], records: &mut Vec<ContactRecord>) {
        records.clear();
        records.par_extend(pairs.par_iter().with_min_len(64).filter_map(|&(a, b)| self.pair::<R>(a as usize, b as usize)));
        if self.walls.is_empty() {
            return;
        }
        // Folded per split and concatenated in order: the same sequence for any thread count.
        let wall_records: Vec<Vec<ContactRecord>> = (0..self.parts.len())
            .into_par_iter()
            .with_min_len(256)
            .fold(Vec::new, |mut acc, a| {
                self.walls_of::<R>(a, &mut acc);
                acc
            })
            .collect();
        for v in wall_records {
            records.extend(v);
        }
    }

    fn params(&self, a: MaterialId, b: MaterialId) -> &PairParams {
        // `prepare` has checked every pair in use.
        self.params.get(a, b).expect("interaction checked in prepare")
    }

    /// Contact of particles at indices a, b (|x_a − x_b| < R_a + R_b holds).
    #[inline]
    fn pair<R: RollingModel>(&self, a: usize, b: usize) -> Option<ContactRecord> {
        let (p, s) = (self.parts, self.state);
        // The particle with the smaller id is i, so the history frame is stable under reordering.
        let (i, j) = if p.id[a] < p.id[b] { (a, b) } else { (b, a) };
        let d = s.position[i] - s.position[j];
        let dist = d.norm();
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let overlap = ri + rj - dist;
        if overlap <= 0.0 || dist == 0.0 {
            return None;
        }
        let n = d / dist;
        let point = s.position[i] - n * (ri - 0.5 * overlap);
        let lever_i = point - s.position[i];
        let lever_j = point - s.position[j];
        let velocity = (s.velocity[i] + s.angular_velocity[i].cross(&lever_i)) - (s.velocity[j] + s.angular_velocity[j].cross(&lever_j));
        let (mi, mj) = (p.mass[i], p.mass[j]);
        let input = ContactInput {
            normal: n,
            overlap,
            lever_i,
            lever_j,
            velocity,
            radius: ri * rj / (ri + rj),
            mass: mi * mj / (mi + mj),
            bodies: Bodies {
                omega_i: s.angular_velocity[i],
                omega_j: s.angular_velocity[j],
                radius_i: ri,
                radius_j: rj,
                mass_i: mi,
                mass_j: mj,
                inertia_i: p.inertia[i],
                inertia_j: p.inertia[j],
                wall: false,
            },
        };
        let key = (p.id[i], Partner::Particle(p.id[j]));
        let mut history = self.hist.get(&key).copied().unwrap_or_default();
        let forces = contact::resolve::<R>(self.params(p.material[i], p.material[j]), &input, &mut history, self.dt);
        Some(ContactRecord { i: key.0, j: key.1, overlap, normal: n, point, forces, history, idx_i: i as u32, idx_j: j as u32 })
    }

    /// History of a wall contact: planes and boxes by their sub-contact id; meshes by matching
    /// the normal to the particle's previous contacts with that wall, so the history follows a
    /// sphere from one triangle to its neighbour.
    fn wall_history(&self, id: ParticleId, w: WallId, sub: u8, normal: &Vec3, mesh: bool, taken: &mut [bool; 8]) -> (u8, ContactHistory) {
        if !mesh {
            return (sub, self.hist.get(&(id, Partner::Wall(w, sub))).copied().unwrap_or_default());
        }
        let mut best: Option<(f64, u8, ContactHistory)> = None;
        for s in 0..crate::walls::MAX_MESH_CONTACTS as u8 {
            if taken[s as usize] {
                continue;
            }
            if let Some(h) = self.hist.get(&(id, Partner::Wall(w, s))) {
                let d = h.normal.dot(normal);
                if d > 0.5 && best.is_none_or(|b| d > b.0) {
                    best = Some((d, s, *h));
                }
            }
        }
        let (s, h) = match best {
            Some((_, s, h)) => (s, h),
            None => {
                let free = (0..crate::walls::MAX_MESH_CONTACTS as u8)
                    .find(|&s| !taken[s as usize] && !self.hist.contains_key(&(id, Partner::Wall(w, s))))
                    .or_else(|| (0..crate::walls::MAX_MESH_CONTACTS as u8).find(|&s| !taken[s as usize]))
                    .unwrap_or(0);
                (free, ContactHistory::default())
            }
        };
        taken[s as usize] = true;
        (s, h)
    }

    /// Contacts of particle `a` with the walls, appended to `out`.
    fn walls_of<R: RollingModel>(&self, a: usize, out: &mut Vec<ContactRecord>) {
        let (p, s) = (self.parts, self.state);
        let x = s.position[a];
        let r = p.radius[a];
        let mut found = Vec::new();
        for (w, wall) in self.walls.iter().enumerate() {
            found.clear();
            wall.contacts(&x, r, &mut found);
            let mut taken = [false; 8];
            for &(sub, wc) in &found {
                let n = wc.normal;
                let point = x - n * (r - 0.5 * wc.overlap);
                let lever_i = point - x;
                let velocity = s.velocity[a] + s.angular_velocity[a].cross(&lever_i) - wall.velocity_at(&point, self.time);
                let input = ContactInput {
                    normal: n,
                    overlap: wc.overlap,
                    lever_i,
                    lever_j: Vec3::zeros(),
                    velocity,
                    radius: r,
                    mass: p.mass[a],
                    bodies: Bodies {
                        omega_i: s.angular_velocity[a],
                        omega_j: wall.angular_velocity(self.time),
                        radius_i: r,
                        radius_j: f64::INFINITY,
                        mass_i: p.mass[a],
                        mass_j: f64::INFINITY,
                        inertia_i: p.inertia[a],
                        inertia_j: f64::INFINITY,
                        wall: true,
                    },
                };
                let wid = WallId(w as u32);
                let (sub, mut history) = self.wall_history(p.id[a], wid, sub, &n, wall.is_mesh(), &mut taken);
                let forces = contact::resolve::<R>(self.params(p.material[a], wall.material), &input, &mut history, self.dt);
                history.normal = n;
                let key = (p.id[a], Partner::Wall(wid, sub));
                out.push(ContactRecord { i: key.0, j: key.1, overlap: wc.overlap, normal: n, point, forces, history, idx_i: a as u32, idx_j: w as u32 });
            }
        }
    }
}
