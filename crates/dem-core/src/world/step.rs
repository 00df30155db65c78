//! The step: prepare the run, evaluate the forces of a state, integrate, accept or recover.

use super::*;

/// The most steps one `run` may ask for (10¹²: at 10⁷ particle-steps per second, a single
/// particle would take a day; a larger count is a unit mistake).
const MAX_RUN_STEPS: f64 = 1e12;

impl Simulation {
    /// Checks that every material pair that can meet has an interaction, compiles the table,
    /// warns about the step, and evaluates the forces of the current state.
    pub(super) fn prepare(&mut self, team: &Team) -> Result<()> {
        if self.state.ready {
            return Ok(());
        }
        self.work.compiled = self.state.interactions.compile(&self.state.materials);
        self.state.rolling_kind = self.rolling_kind_of()?;
        if self.work.compiled.sticky() {
            self.check_adhesion_reach()?;
        }
        if !self.state.particles.is_empty() {
            let vmax = self.state.particles.state.velocity.iter().map(|v| v.norm()).fold(0.0, f64::max);
            if let Ok(s) = suggest_dt(self, (2.0 * vmax).clamp(1.0, f64::MAX)) {
                let again = self.work.dt_reported.is_none_or(|(dt, rec)| dt != self.state.dt || s.recommended < 0.9 * rec);
                if let Some(w) = s.warning(self.state.dt).filter(|_| again) {
                    self.work.warnings.push(w);
                    self.work.dt_reported = Some((self.state.dt, s.recommended));
                }
            }
        }
        let mut state = std::mem::take(&mut self.state.particles.state);
        let result = self.evaluate_forces(&mut state, 0.0, None, None, team);
        self.state.particles.state = state;
        result?;
        self.commit_contacts();
        self.state.ready = true;
        Ok(())
    }

    /// The rolling model of the force loop: the kind every material pair that can meet shares
    /// (`Mixed` when they differ, `None` when nothing can meet); refused if such a pair has no
    /// interaction.
    pub(super) fn rolling_kind_of(&self) -> Result<Option<RollingKind>> {
        let mut used: Vec<MaterialId> = self.state.particles.material.clone();
        used.sort_unstable();
        used.dedup();
        let mut wall_mats: Vec<MaterialId> = self.state.walls.iter().map(|w| w.material).collect();
        wall_mats.sort_unstable();
        wall_mats.dedup();
        // A pair of particles of one material can only meet if there are two of them.
        let count = |m: MaterialId| self.state.particles.material.iter().filter(|&&x| x == m).count();
        let mut kind: Option<RollingKind> = None;
        for (k, &a) in used.iter().enumerate() {
            let self_pair = (count(a) > 1).then_some(&a);
            for &b in self_pair.into_iter().chain(&used[k + 1..]).chain(&wall_mats) {
                let Some(p) = self.state.interactions.get(a, b) else {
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

    /// Refuses a JKR pair whose contacts would hold beyond the neighbour skin (the list and the
    /// wall candidates see a contact only that far past touching): δ_c at the largest radius
    /// (a wall's R* = R, the largest a pair of materials can have) must stay under the skin.
    pub(super) fn check_adhesion_reach(&self) -> Result<()> {
        let radius = &self.state.particles.radius;
        let (rmin, rmax) = radius.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &r| (lo.min(r), hi.max(r)));
        if radius.is_empty() {
            return Ok(());
        }
        let skin = self.skin() * rmin;
        for (&(a, b), q) in self.state.interactions.iter() {
            if !q.cohesion.is_jkr() {
                continue;
            }
            let (Ok(ma), Ok(mb)) = (self.state.materials.get(a, "material"), self.state.materials.get(b, "material")) else { continue };
            let Ok(moduli) = crate::material::EffectiveModuli::of(ma, mb) else { continue };
            let reach = q.cohesion.reach(rmax, moduli.youngs);
            if reach >= skin {
                return Err(DemError::param(
                    "cohesion",
                    format!("jkr between materials {} and {}", a.0, b.0),
                    format!("its contacts hold to δ_c = {reach:.3e} m past touching, beyond the neighbour skin {skin:.3e} m: raise sim.skin or lower the work of adhesion"),
                ));
            }
        }
        Ok(())
    }

    /// Makes the evaluation just done the accepted one: contacts, slots, wall histories and loads.
    pub(super) fn commit_contacts(&mut self) {
        std::mem::swap(&mut self.state.pair_contacts, &mut self.work.pair.next);
        std::mem::swap(&mut self.state.pair_forces, &mut self.work.pair.forces);
        std::mem::swap(&mut self.state.wall_blocks, &mut self.work.next_wall_blocks);
        // The accepted contacts are now in the list's order (see `crate::neighbors`).
        self.state.list.carried = false;
        if let Some(e) = self.work.pending_energy.take() {
            self.state.ledger.commit(&e);
        }
        for w in &mut self.state.walls {
            w.force = Vec3::zeros();
            w.torque = Vec3::zeros();
        }
        // Block by block, each block's sums taken in its pass (in record order).
        for &(w, f, t) in self.state.wall_blocks.iter().flat_map(|b| &b.load) {
            let wall = &mut self.state.walls[w as usize];
            wall.force += f;
            wall.torque += t;
        }
    }

    /// Computes the contacts and total forces of `state`, advancing the springs by `spring_dt`:
    /// brings the neighbour list up to date ([`State::refresh_list`]), then evaluates
    /// ([`State::evaluate`]) into the workspace. See there.
    pub(super) fn evaluate_forces(
        &mut self,
        state: &mut ParticleState,
        spring_dt: f64,
        kick: Option<f64>,
        half: Option<HalfStep>,
        team: &Team,
    ) -> Result<bool> {
        let time = self.state.time + spring_dt;
        let mut lap = Lap::start();
        self.state.refresh_list(state, half.map(|h| h.moved), time)?;
        lap.mark(&mut self.work.timings.neighbor);
        self.state.evaluate(&mut self.work, state, spring_dt, kick, half.is_some(), team)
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
        if every > 0 && self.state.steps > 0 && self.state.steps % every == 0 && self.state.particles.len() >= SORT_MIN_PARTICLES {
            let mut lap = Lap::start();
            self.sort_particles();
            lap.mark(&mut self.work.timings.other);
        }
        let mut lap = Lap::start();
        let dt = self.state.dt;
        let mut next = std::mem::take(&mut self.work.next);
        // The forces are kept once: the current ones go to `next`, where the first half reads
        // them and puts the weights in their place, the start of the new evaluation's sums (a
        // failed step re-derives the old ones in `recover`).
        next.swap_forces(&mut self.state.particles.state);
        let opts = HalfStepOptions { weights: Some(self.state.gravity), moved_from: self.state.list.moved_from() };
        let half = integrator::first_half_on(team, &self.state.particles, &mut next, dt, opts);
        let p = &self.state.particles;
        if !(p.frozen.is_empty() && p.external.is_empty()) {
            self.after_first_half(&mut next);
        }
        if half.fast && !self.work.fast_reported {
            self.report_fast_particle(&next);
        }
        // Walls move to their poses at t + dt; kept to restore if the step fails.
        self.work.saved_poses.clear();
        self.work.saved_poses.extend(self.state.walls.iter().map(|w| w.pose));
        for w in self.state.walls.iter_mut().filter(|w| !w.motion.is_static()) {
            w.pose = w.motion.advance(&w.pose, self.state.time, dt);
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
            next.swap_forces(&mut self.state.particles.state);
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
            return Err(DemError::Diverged {
                step: self.state.steps,
                time: self.state.time,
                particle: self.state.particles.id[k].0,
                quantity: quantity.into(),
            });
        }
        if !self.state.particles.frozen.is_empty() {
            self.hold_frozen(&mut next);
        }
        if self.state.track_energy && !self.state.particles.external.is_empty() {
            self.state.ledger.external_work += self.external_work(&self.state.particles.state, &next);
        }
        std::mem::swap(&mut self.state.particles.state, &mut next);
        self.work.next = next;
        self.commit_contacts();
        if self.state.periodic.active() {
            self.wrap_periodic();
        }
        self.state.steps += 1;
        self.state.time += dt;
        self.work.timings.steps += 1;
        if !self.state.sinks.is_empty() {
            self.apply_sinks()?;
        }
        if !self.state.sources.is_empty() {
            self.apply_sources()?;
        }
        lap.mark(&mut self.work.timings.other);
        Ok(())
    }

    /// After a failed step: puts the walls back, evaluates the forces of the last good state again, with the springs
    /// not advanced, and accepts that, so the contacts, their forces, the particles' forces and
    /// the wall loads describe that state (positions and velocities are kept bit for bit; forces
    /// and histories are re-derived from them, which differs from the step's own evaluation by
    /// the half-step velocity the dashpots saw there). Nothing is booked in the energy ledger.
    pub(super) fn recover(&mut self, team: &Team) {
        for (w, p) in self.state.walls.iter_mut().zip(&self.work.saved_poses) {
            w.pose = *p;
        }
        let mut state = std::mem::take(&mut self.state.particles.state);
        let ok = self.evaluate_forces(&mut state, 0.0, None, None, team).is_ok();
        self.state.particles.state = state;
        self.work.pending_energy = None;
        if ok {
            self.commit_contacts();
        }
    }

    /// Warns (once per simulation) about the first particle that moves more than half its
    /// radius in one step: contacts with thin walls can then be missed and overlaps explode.
    pub(super) fn report_fast_particle(&mut self, next: &ParticleState) {
        let (p, dt) = (&self.state.particles, self.state.dt);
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
            self.state.time,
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
        let n = (duration / self.state.dt).round();
        if n > MAX_RUN_STEPS {
            return Err(DemError::param(
                "duration",
                duration,
                format!("would be {n:.3e} steps of dt = {:e} s, more than {MAX_RUN_STEPS:e} in one call (years of computing): check the units", self.state.dt),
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
