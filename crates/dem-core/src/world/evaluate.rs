//! The evaluation of a state's forces: the neighbour list brought up to date, then the pair and
//! wall contacts and every particle's force sum, written into the workspace. The saved state is
//! only read by the evaluation; accepting it ([`Simulation::commit_contacts`]) is a swap.

use super::*;

impl State {
    /// Brings the neighbour list up to date for the positions of `kin` at `time` (rebuilt if
    /// stale, with the accepted contacts' slots carried over; `moved` is the integrator's
    /// staleness test, when it ran it), and the accepted histories into the layout of the
    /// rolling model in use.
    pub(super) fn refresh_list(&mut self, kin: &ParticleState, moved: Option<bool>, time: f64) -> Result<()> {
        if self.list.is_stale(&kin.position, &self.walls, moved) {
            let ahead = self.skin_steps.map(|k| (k as f64 * self.dt, self.gravity.norm()));
            let rule = SkinRule { fraction: self.skin.unwrap_or(SKIN), ahead, time };
            self.list.rebuild(&self.particles, kin, &self.walls, &mut self.pair_contacts, rule, &self.periodic)?;
        }
        relayout(&mut self.pair_contacts, self.rolling_kind.unwrap_or(RollingKind::None));
        Ok(())
    }

    /// Computes the contacts and total forces of `kin`, advancing the springs by `spring_dt`,
    /// into `work` (the next contacts, their forces and energies, the wall blocks) and
    /// `kin.force`/`torque`; the list must be up to date ([`State::refresh_list`]). `weighed`
    /// says the first half of the step has put each particle's weight in `kin.force` already.
    /// With `kick = Some(dt)` the second half kick of velocity Verlet is applied in the same
    /// pass as each particle's force sum (see [`integrator::second_half_kick`]), and the result
    /// says whether every new velocity is finite.
    ///
    /// A particle's force is summed in list order: its weight, then its pair contacts (by the
    /// pair loop's piece that owns its sum, and the replays of the later pieces, in piece order,
    /// in the sums' pass), then its wall contacts in record order (the sums' pass): the same
    /// bits for any thread count.
    pub(super) fn evaluate(
        &self,
        work: &mut Workspace,
        kin: &mut ParticleState,
        spring_dt: f64,
        kick: Option<f64>,
        weighed: bool,
        team: &Team,
    ) -> Result<bool> {
        let time = self.time + spring_dt;
        let Workspace { compiled, pair, next_wall_blocks, pending_energy, timings, .. } = work;
        let mut lap = Lap::start();
        let (g, mass, inertia) = (self.gravity, &self.particles.mass, &self.particles.inertia);
        let ParticleState { position, velocity, angular_velocity, force, torque } = kin;
        // Every particle's sum starts from its weight (the pairs then add in list order), set
        // here unless the first half of the step did it.
        if !weighed {
            force.par_iter_mut().zip(torque.par_iter_mut()).zip(mass.par_iter()).with_min_len(4096).for_each(|((f, t), &m)| {
                *f = g * m;
                *t = Vec3::zeros();
            });
            // The external forces after the weights, as the step adds them (see `edit`).
            for (k, (ef, et)) in self.particles.external.iter().enumerate() {
                force[k] += ef;
                torque[k] += et;
            }
        }
        let ctx = ForceContext {
            parts: &self.particles,
            state: Kinematics { position, velocity, angular_velocity },
            params: compiled,
            prev_walls: &self.wall_blocks,
            walls: &self.walls,
            dt: spring_dt,
            time,
            masked: self.list.masked_walls(&self.walls),
            track_energy: self.track_energy,
            keep_forces: !self.pair_forces_off,
            team,
            periodic: self.periodic.active().then_some(self.periodic),
        };
        // The rolling model is picked here, once; the loops below are generic over it.
        let kind = self.rolling_kind.unwrap_or(RollingKind::None);
        with_model!(kind, R => {
            // The wall contacts' pieces run in the pair loop's pass (see `Team::run_both`).
            let walls_time = ctx.evaluate_walls::<R, _>(&self.list.wall_mask, next_wall_blocks, |pieces, walls| {
                ctx.evaluate_pairs::<R>(&self.list, &self.pair_contacts, pair, (force, torque), (pieces, walls))
            })?;
            lap.mark(&mut timings.pairs);
            timings.pairs -= walls_time;
            timings.walls += walls_time;
        });
        // Energy sums in a fixed order: pairs in list order, then wall contacts by block.
        *pending_energy = self.track_energy.then(|| {
            let mut sum = ContactEnergy::default();
            pair.energy.iter().chain(next_wall_blocks.iter().flat_map(|b| &b.energy)).for_each(|e| sum.add(e));
            sum
        });
        // Block by block: the contacts whose particle's sum belongs to another piece of the
        // pair loop, in piece order (each particle's sum stays in list order), then the walls
        // (the wall records of a block are in particle order), then the kick.
        let replays = &pair.replays;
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
