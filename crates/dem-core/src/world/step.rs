//! The step: prepare the run, evaluate the forces of a state, integrate, accept or recover.

use super::*;

/// The most steps one `run` may ask for (10¹²: at 10⁷ particle-steps per second, a single
/// particle would take a day; a larger count is a unit mistake).
const MAX_RUN_STEPS: f64 = 1e12;

impl Simulation {
    /// Checks that every material pair that can meet has an interaction, compiles the table,
    /// warns about the step, and evaluates the forces of the current state.
    pub(super) fn prepare(&mut self, team: &Team) -> Result<()> {
        if self.ready {
            return Ok(());
        }
        self.work.compiled = self.interactions.compile(&self.materials);
        self.rolling_kind = self.rolling_kind_of()?;
        if !self.particles.is_empty() {
            let vmax = self.particles.state.velocity.iter().map(|v| v.norm()).fold(0.0, f64::max);
            if let Ok(s) = suggest_dt(self, (2.0 * vmax).clamp(1.0, f64::MAX)) {
                self.work.warnings.extend(s.warning(self.dt));
            }
        }
        let mut state = std::mem::take(&mut self.particles.state);
        let result = self.evaluate_forces(&mut state, 0.0, None, None, team);
        self.particles.state = state;
        result?;
        self.commit_contacts();
        self.ready = true;
        Ok(())
    }

    /// The rolling model of the force loop: the kind every material pair that can meet shares
    /// (`Mixed` when they differ, `None` when nothing can meet); refused if such a pair has no
    /// interaction.
    pub(super) fn rolling_kind_of(&self) -> Result<Option<RollingKind>> {
        let mut used: Vec<MaterialId> = self.particles.material.clone();
        used.sort_unstable();
        used.dedup();
        let mut wall_mats: Vec<MaterialId> = self.walls.iter().map(|w| w.material).collect();
        wall_mats.sort_unstable();
        wall_mats.dedup();
        // A pair of particles of one material can only meet if there are two of them.
        let count = |m: MaterialId| self.particles.material.iter().filter(|&&x| x == m).count();
        let mut kind: Option<RollingKind> = None;
        for (k, &a) in used.iter().enumerate() {
            let self_pair = (count(a) > 1).then_some(&a);
            for &b in self_pair.into_iter().chain(&used[k + 1..]).chain(&wall_mats) {
                let Some(p) = self.interactions.get(a, b) else {
                    return Err(DemError::param("interaction", format!("({}, {})", a.0, b.0), "no interaction set for these materials: call set_interaction"));
                };
                kind = match kind {
                    None => Some(p.rolling.kind()),
                    Some(k) if k == p.rolling.kind() => Some(k),
                    Some(_) => Some(RollingKind::Mixed),
                };
            }
        }
        Ok(kind)
    }

    /// Makes the evaluation just done the accepted one: contacts, slots, wall histories and loads.
    pub(super) fn commit_contacts(&mut self) {
        std::mem::swap(&mut self.pair_contacts, &mut self.work.next_pair_contacts);
        std::mem::swap(&mut self.wall_blocks, &mut self.work.next_wall_blocks);
        // The accepted contacts are now in the list's order (see `crate::neighbors`).
        self.list.carried = false;
        if let Some(e) = self.work.pending_energy.take() {
            self.ledger.commit(&e);
        }
        for w in &mut self.walls {
            w.force = Vec3::zeros();
            w.torque = Vec3::zeros();
        }
        // Block by block, each block's sums taken in its pass (in record order).
        for &(w, f, t) in self.wall_blocks.iter().flat_map(|b| &b.load) {
            let wall = &mut self.walls[w as usize];
            wall.force += f;
            wall.torque += t;
        }
    }

    /// Computes the contacts and total forces of `state`, advancing the springs by `spring_dt`.
    /// Writes `state.force`/`torque`, the next pair contacts and wall blocks; the accepted
    /// contacts and histories are read only. With `kick = Some(dt)` the second half kick of
    /// velocity Verlet is applied in the same pass as each particle's force sum (see
    /// [`integrator::second_half_kick`]), and the result says whether every new velocity is
    /// finite. `half` is what the step's first half did in its pass, when it did
    /// ([`Simulation::step_in_pool`]): the weights are then in `state.force` already, and it
    /// tested the list's staleness.
    pub(super) fn evaluate_forces(
        &mut self,
        state: &mut ParticleState,
        spring_dt: f64,
        kick: Option<f64>,
        half: Option<HalfStep>,
        team: &Team,
    ) -> Result<bool> {
        let time = self.time + spring_dt;
        // The saved state it reads (and the list and contacts it brings up to date), and the
        // workspace it writes the evaluation into.
        let Simulation {
            list,
            particles,
            pair_contacts,
            pair_forces,
            pair_forces_off,
            wall_blocks,
            walls,
            rolling_kind,
            gravity,
            track_energy,
            skin,
            skin_steps,
            dt,
            work,
            ..
        } = self;
        let Workspace { compiled, next_pair_contacts, next_wall_blocks, pair_energy, pending_energy, timings, replays, balance, .. } = work;
        let mut lap = Lap::start();
        {
            if list.is_stale(&state.position, walls, half.map(|h| h.moved)) {
                let rule = SkinRule { fraction: skin.unwrap_or(SKIN), ahead: skin_steps.map(|k| (k as f64 * *dt, gravity.norm())), time };
                list.rebuild(particles, &state.position, &state.velocity, walls, pair_contacts, rule)?;
            }
            lap.mark(&mut timings.neighbor);
            let (g, mass, inertia) = (*gravity, &particles.mass, &particles.inertia);
            let ParticleState { position, velocity, angular_velocity, force, torque } = state;
            // Every particle's sum starts from its weight (the pairs then add in list order),
            // set here unless the first half of the step did it.
            if half.is_none() {
                force.par_iter_mut().zip(torque.par_iter_mut()).zip(mass.par_iter()).with_min_len(4096).for_each(|((f, t), &m)| {
                    *f = g * m;
                    *t = Vec3::zeros();
                });
            }
            let ctx = ForceContext {
                parts: particles,
                state: Kinematics { position, velocity, angular_velocity },
                params: compiled,
                prev_walls: wall_blocks,
                walls,
                dt: spring_dt,
                time,
                masked: list.masked_walls(walls),
                track_energy: *track_energy,
                team,
            };
            // The rolling model is picked here, once; the loops below are generic over it.
            let (next, blocks) = (&mut *next_pair_contacts, &mut *next_wall_blocks);
            let energy = track_energy.then_some(&mut *pair_energy);
            let kind = rolling_kind.unwrap_or(RollingKind::None);
            relayout(pair_contacts, kind);
            let cur = &*pair_contacts;
            with_model!(kind, R => {
                let forces = if *pair_forces_off { None } else { Some(&mut *pair_forces) };
                // The wall contacts' pieces run in the pair loop's pass (see `Team::run_both`).
                // (The candidate masks are lent to the walls for it, out of the list that the
                // pair loop writes to.)
                let mask = std::mem::take(&mut list.wall_mask);
                let walls_time = ctx.evaluate_walls::<R, _>(&mask, blocks, |pieces, work| {
                    ctx.evaluate_pairs::<R>(list, cur, next, forces, energy, (force, torque), replays, balance, (pieces, work))
                });
                list.wall_mask = mask;
                let walls_time = walls_time?;
                lap.mark(&mut timings.pairs);
                timings.pairs -= walls_time;
                timings.walls += walls_time;
            });
            // Energy sums in a fixed order: pairs in list order, then wall contacts by block.
            *pending_energy = track_energy.then(|| {
                let mut sum = ContactEnergy::default();
                pair_energy.iter().chain(next_wall_blocks.iter().flat_map(|b| &b.energy)).for_each(|e| sum.add(e));
                sum
            });
            // Block by block: the contacts whose particle's sum belongs to another piece of the
            // pair loop, in piece order (each particle's sum stays in list order), then the
            // walls (the wall records of a block are in particle order), then the kick.
            let replays = &*replays;
            let blocks = &*next_wall_blocks;
            let n = force.len();
            let (fs, ts, vs, ws) = (Disjoint::new(force), Disjoint::new(torque), Disjoint::new(velocity), Disjoint::new(angular_velocity));
            let all_finite = std::sync::atomic::AtomicBool::new(true);
            team.run_ranges(n.div_ceil(WALL_BLOCK), BLOCKS_PER_PIECE, &|piece| {
                let mut finite = true;
                for b in piece {
                    let r = piece_range(b, WALL_BLOCK, n);
                    // SAFETY: each piece alone touches the particles of its blocks.
                    let (fs, ts, vs, ws) = unsafe { (fs.slice(r.clone()), ts.slice(r.clone()), vs.slice(r.clone()), ws.slice(r.clone())) };
                    for rep in replays.iter().filter_map(|p| p.block.get(b)).flatten() {
                        let k = rep.particle as usize - r.start;
                        rep.forces.add_to(rep.j_side, &mut fs[k], &mut ts[k]);
                    }
                    let recs: &[WallRecord] = blocks.get(b).map_or(&[], |bl| &bl.records);
                    let mut cursor = 0;
                    for (o, (((fk, tk), vk), wk)) in fs.iter_mut().zip(ts.iter_mut()).zip(vs.iter_mut()).zip(ws.iter_mut()).enumerate() {
                        let k = r.start + o;
                        let (mut f, mut t) = (*fk, *tk);
                        while let Some(r) = recs.get(cursor).filter(|r| r.a as usize == k) {
                            f += r.forces.force;
                            t += r.forces.torque;
                            cursor += 1;
                        }
                        *fk = f;
                        *tk = t;
                        if let Some(dt) = kick {
                            finite &= integrator::second_half_kick(vk, wk, &f, &t, mass[k], inertia[k], dt);
                        }
                    }
                }
                if !finite {
                    all_finite.store(false, std::sync::atomic::Ordering::Relaxed);
                }
            });
            let finite = all_finite.into_inner();
            lap.mark(&mut timings.reduce);
            Ok(finite)
        }
    }

    /// Advances one step of velocity Verlet. On divergence the state, histories and contacts
    /// stay those of the start of the step.
    pub fn step(&mut self) -> Result<()> {
        self.step_n(1)
    }

    /// The pool the loops run on: the one set by [`Simulation::set_threads`], or one shared
    /// default pool with a thread per core.
    pub(super) fn pool(&self) -> Arc<rayon::ThreadPool> {
        static DEFAULT: OnceLock<Arc<rayon::ThreadPool>> = OnceLock::new();
        self.work
            .pool
            .clone()
            .unwrap_or_else(|| DEFAULT.get_or_init(|| Arc::new(rayon::ThreadPoolBuilder::new().build().expect("rayon's default thread pool"))).clone())
    }

    /// One step; runs on a worker of the pool (see [`Simulation::step_n`]).
    pub(super) fn step_in_pool(&mut self, team: &Team) -> Result<()> {
        self.prepare(team)?;
        let every = self.sort_every();
        if every > 0 && self.steps > 0 && self.steps % every == 0 && self.particles.len() >= SORT_MIN_PARTICLES {
            let mut lap = Lap::start();
            self.sort_particles();
            lap.mark(&mut self.work.timings.other);
        }
        let mut lap = Lap::start();
        let dt = self.dt;
        let mut next = std::mem::take(&mut self.work.next);
        // The forces are kept once: the current ones go to `next`, where the first half reads
        // them and puts the weights in their place, the start of the new evaluation's sums (a
        // failed step re-derives the old ones in `recover`).
        next.swap_forces(&mut self.particles.state);
        let opts = HalfStepOptions { weights: Some(self.gravity), moved_from: self.list.moved_from() };
        let half = integrator::first_half_on(team, &self.particles, &mut next, dt, opts);
        if half.fast && !self.work.fast_reported {
            self.report_fast_particle(&next);
        }
        // Walls move to their poses at t + dt; kept to restore if the step fails.
        self.work.saved_poses.clear();
        self.work.saved_poses.extend(self.walls.iter().map(|w| w.pose));
        for w in self.walls.iter_mut().filter(|w| !w.motion.is_static()) {
            w.pose = w.motion.advance(&w.pose, self.time, dt);
        }
        // Positions are checked before the neighbour search sees them, velocities after the kick
        // (each half step reports; the culprit is looked up only then).
        let mut bad = half.non_finite;
        let mut evaluated = None;
        if !bad {
            lap.mark(&mut self.work.timings.integrate);
            // The second half kick is applied in the force evaluation's per-particle pass.
            evaluated = Some(self.evaluate_forces(&mut next, dt, Some(dt), Some(half), team));
            lap = Lap::start();
            bad = !matches!(evaluated, Some(Ok(true)));
        }
        // A failed step gives the force buffers back (`recover` re-derives their contents).
        if bad {
            next.swap_forces(&mut self.particles.state);
        }
        if let Some(Err(e)) = evaluated {
            self.work.next = next;
            self.recover(team);
            return Err(e);
        }
        lap.mark(&mut self.work.timings.integrate);
        if let Some((k, quantity)) = bad.then(|| integrator::first_non_finite(&next)).flatten() {
            self.work.next = next;
            self.recover(team);
            return Err(DemError::Diverged { step: self.steps, time: self.time, particle: self.particles.id[k].0, quantity: quantity.into() });
        }
        std::mem::swap(&mut self.particles.state, &mut next);
        self.work.next = next;
        self.commit_contacts();
        self.steps += 1;
        self.time += dt;
        self.work.timings.steps += 1;
        lap.mark(&mut self.work.timings.other);
        Ok(())
    }

    /// After a failed step: puts the walls back, evaluates the forces of the last good state again, with the springs
    /// not advanced, and accepts that, so the contacts, their forces, the particles' forces and
    /// the wall loads describe that state (positions and velocities are kept bit for bit; forces
    /// and histories are re-derived from them, which differs from the step's own evaluation by
    /// the half-step velocity the dashpots saw there). Nothing is booked in the energy ledger.
    pub(super) fn recover(&mut self, team: &Team) {
        for (w, p) in self.walls.iter_mut().zip(&self.work.saved_poses) {
            w.pose = *p;
        }
        let mut state = std::mem::take(&mut self.particles.state);
        let ok = self.evaluate_forces(&mut state, 0.0, None, None, team).is_ok();
        self.particles.state = state;
        self.work.pending_energy = None;
        if ok {
            self.commit_contacts();
        }
    }

    /// Warns (once per simulation) about the first particle that moves more than half its
    /// radius in one step: contacts with thin walls can then be missed and overlaps explode.
    pub(super) fn report_fast_particle(&mut self, next: &ParticleState) {
        let (p, dt) = (&self.particles, self.dt);
        let Some(k) = (0..p.len()).find(|&k| (next.position[k] - p.state.position[k]).norm() > 0.5 * p.radius[k]) else {
            return;
        };
        self.work.fast_reported = true;
        let (v, r) = (next.velocity[k].norm(), p.radius[k]);
        self.work.warnings.push(format!(
            "particle {} moves {:.3e} m in one step at t = {:.6} s, {:.2} of its radius (speed {:.3} m/s): more than half a radius per step \
             can carry it through a thin wall and makes overlaps explode. Something launched it, or dt is too large for this speed: \
             dt <= {:.3e} s keeps it under half a radius. (Reported once per simulation.)",
            p.id[k].0,
            v * dt,
            self.time,
            v * dt / r,
            v,
            0.5 * r / v
        ));
    }

    /// Runs `n` steps, stopping at the first error. The whole loop runs on one worker of the
    /// pool, so the parallel loops of each step are started from inside it, with no hand-over
    /// from the caller's thread per step.
    pub fn step_n(&mut self, n: u64) -> Result<()> {
        let pool = self.pool();
        pool.install(|| {
            // The pool's other threads stay on hand for the whole call (see `crate::team`).
            Team::with_helpers(rayon::current_num_threads(), |team| {
                for _ in 0..n {
                    self.step_in_pool(team)?;
                }
                Ok(())
            })
        })
    }

    /// Number of steps that `duration` (s) takes, rounded to the nearest step.
    pub fn steps_for(&self, duration: f64) -> Result<u64> {
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(DemError::param("duration", duration, "must be finite and >= 0"));
        }
        let n = (duration / self.dt).round();
        if n > MAX_RUN_STEPS {
            return Err(DemError::param(
                "duration",
                duration,
                format!("would be {n:.3e} steps of dt = {:e} s, more than {MAX_RUN_STEPS:e} in one call (years of computing): check the units", self.dt),
            ));
        }
        Ok(n as u64)
    }

    /// Runs for `duration` seconds (rounded to whole steps).
    pub fn run(&mut self, duration: f64) -> Result<()> {
        let n = self.steps_for(duration)?;
        self.step_n(n)
    }
}
