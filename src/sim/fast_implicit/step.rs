//! One substep of the local/global solve (see the parent module).

use super::{
    local, FastImplicit, Pair, SolverError, CHEBYSHEV_DELAY, CHEBYSHEV_RHO, CONTACT_JOIN,
    CONTACT_KEEP, CONTACT_WEIGHT, ITERATIONS, MAX_ITERATIONS, NONE, PAIR_TILE, TOLERANCE,
    UNSETTLED, V4,
};
use crate::sim::contact::point_capsule;
use crate::sim::simd::{FlushSubnormals, Isa};
use crate::sim::solver::{chebyshev_weight, SolverHost, SolverView, SubstepSolver};
use crate::sim::Real;

impl SubstepSolver for FastImplicit {
    /// Advance the host by `h`: capsules and pins must already be at the end of the substep.
    /// `time` is the end-of-step time (wind). False when there is no factor or the iteration
    /// did not settle (a violent impact on a thin capsule can make the projected iteration
    /// cycle): the state is untouched and the caller carries the substep by Newton–CG.
    fn substep<H: SolverHost>(&mut self, host: &mut H, h: Real, time: f64) -> bool {
        if h <= 0.0 || self.free.is_empty() {
            // Nothing to advance, or everything is pinned: nothing to solve.
            return true;
        }
        // The factorization and the solves make subnormals at 16k particles (`FlushSubnormals`).
        let _flush = FlushSubnormals::new();
        let mut sim = host.view();
        let solved = self
            .ensure_factor(sim.cloth(), sim.mass, sim.params(), h)
            .is_ok()
            && self.solve(&mut sim, h, time);
        if solved {
            self.stats.solves += 1;
        } else {
            self.stats.fallbacks += 1;
        }
        solved
    }
}

impl FastImplicit {
    /// Returns false (state untouched) when the last iteration still moved a particle more
    /// than [`UNSETTLED`] or a refactorization failed.
    ///
    /// Contacts are in the matrix (Bouaziz et al. 2014, "Projective Dynamics"): a contact
    /// pair is the energy `½ w ‖x_i − P(x_i)‖²`, `P` the projection onto its half-space, with
    /// weight `w` only on the particles in contact. The local step projects (`P(x_i)`), the
    /// global step has `w` on the particle's diagonal; the whole iteration is then block
    /// descent on one convex energy and cannot cycle. The contact set is chosen from the
    /// inertial prediction and grows within the step when the iterate pushes a candidate in;
    /// the factor follows by rank-one updates.
    fn solve(&mut self, sim: &mut SolverView<'_>, h: Real, time: f64) -> bool {
        #[cfg(target_arch = "x86_64")]
        // The host's instruction set (tests force each one).
        if sim.isa != Isa::Scalar {
            // SAFETY: AVX2 was detected (AVX-512 CPUs have it).
            return unsafe { self.solve_avx2(sim, h, time) };
        }
        self.solve_with(sim, h, time)
    }

    /// [`solve`](Self::solve) compiled for AVX2: the same operations (no FMA), so the same
    /// bits, with the particle loops on 8 lanes instead of SSE's 4.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn solve_avx2(&mut self, sim: &mut SolverView<'_>, h: Real, time: f64) -> bool {
        self.solve_with(sim, h, time)
    }

    /// [`solve`](Self::solve)'s body; it and the steps it calls are inlined into each
    /// instruction set's copy.
    #[inline(always)]
    fn solve_with(&mut self, sim: &mut SolverView<'_>, h: Real, time: f64) -> bool {
        self.predict(sim, h, time);
        self.find_pairs(sim, h);
        if self.choose_contacts(sim, h).is_err() {
            return false;
        }
        let rho2 = CHEBYSHEV_RHO * CHEBYSHEV_RHO;
        let mut omega: Real = 1.0;
        let mut last = 0.0;
        // Iterations since the matrix last changed (Chebyshev restarts then).
        let mut run = 0;
        // A step still moving more than [`UNSETTLED`] after [`ITERATIONS`] (typically a contact
        // joined in the last iterations and restarted the iteration) gets more, up to
        // [`MAX_ITERATIONS`], before it is handed to the fallback; a settled step is unchanged.
        for k in 1..=MAX_ITERATIONS {
            self.global_step(sim.isa);
            // Chebyshev: x = ω (x̂ − x_{k−1}) + x_{k−1}.
            omega = chebyshev_weight(run, CHEBYSHEV_DELAY, rho2, omega);
            last = self.accelerate(omega, run == 0);
            run += 1;
            self.stats.iterations += 1;
            match self.join_contacts(sim, h) {
                Ok(0) => {}
                Ok(_) => run = 0,
                Err(_) => return false,
            }
            if (last < TOLERANCE && run > 0) || (k >= ITERATIONS && last <= UNSETTLED) {
                break;
            }
        }
        self.stats.last_update = last;
        if last > UNSETTLED {
            return false;
        }
        self.contact_budget(sim);
        self.project(sim);
        self.friction(sim, h);
        self.finish(sim, h);
        true
    }

    /// Weight of a contact on free slot `f`: [`CONTACT_WEIGHT`] times its own diagonal.
    #[inline(always)]
    fn contact_weight(&self, f: usize) -> Real {
        CONTACT_WEIGHT * self.base_diag[f]
    }

    /// The step's contact set: candidates whose inertial prediction (the first iterate) is
    /// behind their plane, and, so that a resting contact does not leave and rejoin the
    /// matrix every step, those of a particle in the matrix last step that are within
    /// [`CONTACT_KEEP`] of it. A particle's weight is shared by its contacts, so it changes
    /// only when the particle enters or leaves contact; the factor follows by rank-one updates.
    #[inline(always)]
    fn choose_contacts(&mut self, sim: &SolverView<'_>, h: Real) -> Result<(), SolverError> {
        self.want.iter_mut().for_each(|w| *w = 0.0);
        let mut count = 0;
        for k in 0..self.pairs.len() {
            let pr = self.pairs[k];
            let i = pr.i as usize;
            let f = self.slot[i] as usize;
            let d = pr.n[0] * self.x[0][i] + pr.n[1] * self.x[1][i] + pr.n[2] * self.x[2][i];
            let keep = if self.cw[f] > 0.0 { CONTACT_KEEP } else { 0.0 };
            if pr.offset - d > -keep {
                // Count the particle's contacts in `want` first.
                self.pairs[k].w = 1.0;
                self.want[f] += 1.0;
                count += 1;
            }
        }
        for k in 0..self.pairs.len() {
            let pr = self.pairs[k];
            if pr.w > 0.0 {
                let f = self.slot[pr.i as usize] as usize;
                self.pairs[k].w = self.contact_weight(f) / self.want[f];
            }
        }
        for f in 0..self.want.len() {
            if self.want[f] > 0.0 {
                self.want[f] = self.contact_weight(f);
            }
        }
        self.stats.last_contacts = count;
        self.sync_weights(sim.cloth(), sim.mass, sim.params(), h, sim.isa)
    }

    /// Candidates the iterate has pushed deeper than [`CONTACT_JOIN`] behind their plane
    /// join the matrix (the set only grows within a step, so this ends). Returns how many
    /// joined.
    #[inline(always)]
    fn join_contacts(&mut self, sim: &SolverView<'_>, h: Real) -> Result<usize, SolverError> {
        let mut joined = 0;
        for k in 0..self.pairs.len() {
            let pr = self.pairs[k];
            if pr.w > 0.0 {
                continue;
            }
            let i = pr.i as usize;
            let d = pr.n[0] * self.x[0][i] + pr.n[1] * self.x[1][i] + pr.n[2] * self.x[2][i];
            if pr.offset - d > CONTACT_JOIN {
                let f = self.slot[i] as usize;
                let w = self.contact_weight(f);
                self.pairs[k].w = w;
                self.want[f] += w;
                joined += 1;
            }
        }
        if joined > 0 {
            self.sync_weights(sim.cloth(), sim.mass, sim.params(), h, sim.isa)?;
        }
        self.stats.last_contacts += joined;
        self.stats.contact_joins += joined as u64;
        Ok(joined)
    }

    /// Each loaded contact's normal push over the step, `w·gap/m` (its impulse as a
    /// displacement): the friction budget, with the contact's normal and capsule point.
    #[inline(always)]
    fn contact_budget(&mut self, sim: &SolverView<'_>) {
        for k in 0..self.pairs.len() {
            let pr = self.pairs[k];
            let i = pr.i as usize;
            if pr.w <= 0.0 {
                continue;
            }
            let d = pr.n[0] * self.x[0][i] + pr.n[1] * self.x[1][i] + pr.n[2] * self.x[2][i];
            let gap = pr.offset - d;
            if gap > 0.0 {
                self.push[i] += pr.w * gap / sim.mass[i].max(1e-30);
                self.touch[i] = (pr.c, pr.s);
                for a in 0..3 {
                    self.normal[a][i] = pr.n[a];
                }
            }
        }
    }

    /// Start-of-step state, inertial prediction `y` (the first iterate) and the constant part
    /// of the right-hand side.
    #[inline(always)]
    fn predict(&mut self, sim: &SolverView<'_>, h: Real, time: f64) {
        let s = sim.state();
        let p = sim.params();
        let cloth = sim.cloth();
        let w = &p.wind;
        let gust = w.strength
            * (std::f64::consts::TAU * w.frequency as f64 * time + w.phase as f64).sin() as Real;
        let wind = [gust * w.direction.cos(), gust * w.direction.sin(), 0.0];
        let g = p.gravity;
        let pos = [&s.x, &s.y, &s.z];
        let vel = [&s.vx, &s.vy, &s.vz];
        for a in 0..3 {
            self.xn[a].copy_from_slice(pos[a]);
            self.x[a].copy_from_slice(pos[a]);
        }
        let drag = p.cloth.air_drag;
        for (f, &i) in self.free.iter().enumerate() {
            let i = i as usize;
            let m = sim.mass[i];
            let area = cloth.area[i];
            for a in 0..3 {
                let fext = m * g[a] + area * wind[a];
                let y = pos[a][i] + h * vel[a][i] + h * h * fext / m.max(1e-30);
                self.x[a][i] = y;
                self.rhs0[a][f] = m * y + h * drag * area * pos[a][i];
            }
        }
        // Dashpots (implicit, isotropic) and springs to pinned particles.
        for sp in 0..self.si.len() {
            let (i, j) = (self.si[sp] as usize, self.sj[sp] as usize);
            let (fi, fj) = (self.slot[i], self.slot[j]);
            let (hc, hhk) = (h * self.c[sp], h * h * self.k[sp]);
            for a in 0..3 {
                let (xi, xj) = (pos[a][i], pos[a][j]);
                match (fi != NONE, fj != NONE) {
                    (true, true) => {
                        self.rhs0[a][fi as usize] += hc * (xi - xj);
                        self.rhs0[a][fj as usize] -= hc * (xi - xj);
                    }
                    (true, false) => {
                        self.rhs0[a][fi as usize] += hc * (xi + h * vel[a][j]) + hhk * xj;
                    }
                    (false, true) => {
                        self.rhs0[a][fj as usize] += hc * (xj + h * vel[a][i]) + hhk * xi;
                    }
                    (false, false) => {}
                }
            }
        }
        for a in 0..3 {
            self.prev[a].copy_from_slice(&self.x[a]);
            self.prev2[a].copy_from_slice(&self.x[a]);
        }
        self.push.iter_mut().for_each(|v| *v = 0.0);
        self.touch.iter_mut().for_each(|t| *t = (NONE, 0.0));
    }

    /// Local step (spring directions at the current iterate) and global solve into `x`. The
    /// right-hand side is built straight in the factor's order, and the solution read from it.
    #[inline(always)]
    fn global_step(&mut self, isa: Isa) {
        self.spring_pulls(isa);
        let Some(fac) = self.factor.as_mut() else {
            return;
        };
        let ([ax, ay, az], [r0, r1, r2]) = (&self.acc, &self.rhs0);
        for ((w, &f), &i) in fac.work.iter_mut().zip(&fac.perm).zip(&self.order) {
            let (f, i) = (f as usize, i as usize);
            *w = V4([r0[f] + ax[i], r1[f] + ay[i], r2[f] + az[i], 0.0]);
        }
        let [x, y, z] = &self.x;
        for (i, p) in self.xp.iter_mut().enumerate() {
            *p = V4([x[i], y[i], z[i], 0.0]);
        }
        let xp = &self.xp;
        // Contacts: w P(x_i), the iterate projected onto the contact's half-space.
        for pr in &self.pairs {
            if pr.w <= 0.0 {
                continue;
            }
            let i = pr.i as usize;
            let p = xp[i].0;
            let gap = (pr.offset - (pr.n[0] * p[0] + pr.n[1] * p[1] + pr.n[2] * p[2])).max(0.0);
            let proj = V4([
                p[0] + gap * pr.n[0],
                p[1] + gap * pr.n[1],
                p[2] + gap * pr.n[2],
                0.0,
            ]);
            let k = fac.inv_perm[self.slot[i] as usize] as usize;
            fac.work[k].add_scaled(pr.w, proj);
        }
        fac.substitute(isa);
        for (w, &i) in fac.work.iter().zip(&self.order) {
            let (v, i) = (w.0, i as usize);
            self.x[0][i] = v[0];
            self.x[1][i] = v[1];
            self.x[2][i] = v[2];
        }
    }

    /// `J d` of the local step at the iterate, per particle into `acc`: the stencil families
    /// in vectors, then the listed springs (seams and the like) one by one.
    #[inline(always)]
    fn spring_pulls(&mut self, isa: Isa) {
        let x = [&self.x[0][..], &self.x[1][..], &self.x[2][..]];
        self.acc.iter_mut().for_each(|a| a.fill(0.0));
        for fam in &self.families {
            let kr = &self.fam_kr[fam.start..fam.start + fam.len];
            let [p0, p1, p2] = &mut self.pull;
            local::family_pull(isa, x, kr, fam.offset, [p0, p1, p2]);
            for (acc, pull) in self.acc.iter_mut().zip(&self.pull) {
                local::spread(acc, pull, fam.offset, fam.len);
            }
        }
        for s in self.fam_pos.len()..self.si.len() {
            let (i, j) = (self.si[s] as usize, self.sj[s] as usize);
            let d = [0, 1, 2].map(|a| x[a][i] - x[a][j]);
            let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            if len2 <= 1e-24 {
                continue;
            }
            let w = self.kr[s] / len2.sqrt();
            for a in 0..3 {
                self.acc[a][i] += w * d[a];
                self.acc[a][j] -= w * d[a];
            }
        }
    }

    /// Chebyshev blend of the new iterate with the one before last; returns the largest move.
    /// Over every particle in order, so that it vectorizes: a pinned particle keeps its
    /// values (its iterate never moves) and adds no move.
    #[inline(always)]
    fn accelerate(&mut self, omega: Real, first: bool) -> Real {
        let n = self.slot.len();
        let [x0, x1, x2] = &mut self.x;
        let [p0, p1, p2] = &mut self.prev;
        let [q0, q1, q2] = &mut self.prev2;
        let (x, p, q) = (
            [&mut x0[..n], &mut x1[..n], &mut x2[..n]],
            [&mut p0[..n], &mut p1[..n], &mut p2[..n]],
            [&mut q0[..n], &mut q1[..n], &mut q2[..n]],
        );
        let slot = &self.slot[..n];
        let mut worst: Real = 0.0;
        for i in 0..n {
            let free = slot[i] != NONE;
            let mut d2 = 0.0;
            for a in 0..3 {
                let hat = x[a][i];
                let v = if first {
                    hat
                } else {
                    omega * (hat - q[a][i]) + q[a][i]
                };
                let d = v - p[a][i];
                d2 += d * d;
                q[a][i] = if free { p[a][i] } else { q[a][i] };
                p[a][i] = if free { v } else { p[a][i] };
                x[a][i] = if free { v } else { hat };
            }
            worst = worst.max(if free { d2 } else { 0.0 });
        }
        worst.sqrt()
    }

    /// Candidate particle–capsule pairs: particles whose start or predicted place lies in an
    /// active capsule's box grown by how far the cloth can move in the step.
    #[inline(always)]
    fn find_pairs(&mut self, sim: &SolverView<'_>, h: Real) {
        self.pairs.clear();
        // The largest squares first, one square root each: both maps are monotone, so this is
        // the largest root (the same bits).
        let n = self.slot.len();
        let ([x0, x1, x2], [n0, n1, n2]) = (&self.x, &self.xn);
        let mut moved: Real = 0.0;
        for i in 0..n {
            let d = [x0[i] - n0[i], x1[i] - n1[i], x2[i] - n2[i]];
            moved = moved.max(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        }
        let s = sim.state();
        let (vx, vy, vz, slot) = (&s.vx[..n], &s.vy[..n], &s.vz[..n], &self.slot[..n]);
        let mut pin_speed: Real = 0.0;
        for i in 0..n {
            let v2 = vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
            pin_speed = pin_speed.max(if slot[i] == NONE { v2 } else { 0.0 });
        }
        let travel = moved.sqrt().max(h * pin_speed.sqrt());
        let skin = sim.params().collision.thickness;
        let margin = skin + 2.0 * travel + 0.01;
        self.tile_boxes();
        let active = sim.active_capsules();
        for (c, f) in sim.cap_frames.iter().enumerate() {
            if !active.get(c).copied().unwrap_or(true) {
                continue;
            }
            let r = f.ra.max(f.rb) + margin;
            let lo = [0, 1, 2].map(|k| f.a[k].min(f.b[k]) - r);
            let hi = [0, 1, 2].map(|k| f.a[k].max(f.b[k]) + r);
            let inside = |p: [Real; 3]| (0..3).all(|k| p[k] >= lo[k] && p[k] <= hi[k]);
            // A particle inside the capsule's box is in a tile whose box meets it, so the
            // pairs and their order are those of the plain particle loop.
            let meets =
                |b: &([Real; 3], [Real; 3])| (0..3).all(|k| b.0[k] <= hi[k] && lo[k] <= b.1[k]);
            for (t, _) in self.tiles.iter().enumerate().filter(|(_, b)| meets(b)) {
                let tile = &self.free[t * PAIR_TILE..((t + 1) * PAIR_TILE).min(self.free.len())];
                for &i in tile {
                    let i = i as usize;
                    let x0 = [self.xn[0][i], self.xn[1][i], self.xn[2][i]];
                    if !inside(x0) || self.pairs.len() == self.pairs.capacity() {
                        continue;
                    }
                    let q = point_capsule(f, x0);
                    if q.distance - skin > margin {
                        continue;
                    }
                    let n = q.normal;
                    let offset = n[0] * x0[0] + n[1] * x0[1] + n[2] * x0[2] - (q.distance - skin);
                    self.pairs.push(Pair {
                        i: i as u32,
                        c: c as u32,
                        n,
                        offset,
                        s: q.s,
                        w: 0.0,
                    });
                }
            }
        }
        self.stats.last_pairs = self.pairs.len();
    }

    /// The box of each [`PAIR_TILE`] free slots' start-of-step places, into `tiles`.
    #[inline(always)]
    fn tile_boxes(&mut self) {
        for (b, tile) in self.tiles.iter_mut().zip(self.free.chunks(PAIR_TILE)) {
            let mut lo = [Real::INFINITY; 3];
            let mut hi = [Real::NEG_INFINITY; 3];
            for &i in tile {
                for k in 0..3 {
                    let v = self.xn[k][i as usize];
                    lo[k] = lo[k].min(v);
                    hi[k] = hi[k].max(v);
                }
            }
            *b = (lo, hi);
        }
    }

    /// Put any candidate particle still inside its capsule (plus the skin) on its surface:
    /// the residue the contact weight leaves, and the capsule's curve beyond the plane. The
    /// correction adds to the contact's friction budget.
    #[inline(always)]
    fn project(&mut self, sim: &SolverView<'_>) {
        let skin = sim.params().collision.thickness;
        for k in 0..self.pairs.len() {
            let pr = self.pairs[k];
            let i = pr.i as usize;
            let p = [self.x[0][i], self.x[1][i], self.x[2][i]];
            let q = point_capsule(&sim.cap_frames[pr.c as usize], p);
            let gap = skin - q.distance;
            if gap > 0.0 {
                for a in 0..3 {
                    self.x[a][i] += gap * q.normal[a];
                    self.normal[a][i] = q.normal[a];
                }
                self.push[i] += gap;
                self.touch[i] = (pr.c, q.s);
            }
        }
    }

    /// Coulomb friction: slip relative to the moving capsule's surface over the step is
    /// removed up to `μ` times the contact's last normal correction (position-based friction).
    #[inline(always)]
    fn friction(&mut self, sim: &SolverView<'_>, h: Real) {
        let mu = sim.params().collision.friction;
        for &i in &self.free {
            let i = i as usize;
            let (c, s) = self.touch[i];
            if c == NONE || mu <= 0.0 {
                continue;
            }
            let (va, vb) = sim.cap_vel[c as usize];
            let n = [self.normal[0][i], self.normal[1][i], self.normal[2][i]];
            let mut d = [0.0; 3];
            for a in 0..3 {
                let vs = va[a] + (vb[a] - va[a]) * s;
                d[a] = self.x[a][i] - self.xn[a][i] - h * vs;
            }
            let dn = d[0] * n[0] + d[1] * n[1] + d[2] * n[2];
            let t = [d[0] - dn * n[0], d[1] - dn * n[1], d[2] - dn * n[2]];
            let tl = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
            if tl <= 1e-12 {
                continue;
            }
            let budget = mu * self.push[i];
            let cut = if tl <= budget { 1.0 } else { budget / tl };
            for a in 0..3 {
                self.x[a][i] -= cut * t[a];
            }
        }
    }

    /// Velocities and the state write-back; penetration for the report.
    #[inline(always)]
    fn finish(&mut self, sim: &mut SolverView<'_>, h: Real) {
        let inv_h = 1.0 / h;
        let skin = sim.params().collision.thickness;
        let mut pen: Real = 0.0;
        for k in 0..self.pairs.len() {
            let (i, c) = (self.pairs[k].i as usize, self.pairs[k].c as usize);
            let q = point_capsule(
                &sim.cap_frames[c],
                [self.x[0][i], self.x[1][i], self.x[2][i]],
            );
            let d = (skin - q.distance).max(0.0);
            sim.penetration[i] = sim.penetration[i].max(d);
            pen = pen.max(d);
        }
        let _ = pen;
        let st = &mut sim.state;
        let (pos, vel) = (
            [&mut st.x, &mut st.y, &mut st.z],
            [&mut st.vx, &mut st.vy, &mut st.vz],
        );
        let [px, py, pz] = pos;
        let [vx, vy, vz] = vel;
        for (a, (p, v)) in [(px, vx), (py, vy), (pz, vz)].into_iter().enumerate() {
            for &i in &self.free {
                let i = i as usize;
                v[i] = (self.x[a][i] - self.xn[a][i]) * inv_h;
                p[i] = self.x[a][i];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::solver::SolverHost;
    use crate::sim::{BodyModel, GarmentSpec, Integrator, SimParams, Simulation, SkirtSpec};
    use crate::skeleton::demo::HulaDancer;

    /// The candidate search particle by particle, one square root per particle for the
    /// travel: what `find_pairs` did before it tested tiles.
    fn plain_pairs(fi: &FastImplicit, sim: &SolverView<'_>, h: Real) -> Vec<Pair> {
        let mut travel: Real = 0.0;
        for i in 0..fi.x[0].len() {
            let d = [0, 1, 2].map(|a| fi.x[a][i] - fi.xn[a][i]);
            travel = travel.max((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
        }
        let s = sim.state();
        for i in (0..s.x.len()).filter(|&i| fi.slot[i] == NONE) {
            let v = [s.vx[i], s.vy[i], s.vz[i]];
            travel = travel.max(h * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
        }
        let skin = sim.params().collision.thickness;
        let margin = skin + 2.0 * travel + 0.01;
        let mut pairs = vec![];
        for (c, f) in sim.cap_frames.iter().enumerate() {
            if !sim.active_capsules()[c] {
                continue;
            }
            let r = f.ra.max(f.rb) + margin;
            for &i in &fi.free {
                let i = i as usize;
                let x0 = [fi.xn[0][i], fi.xn[1][i], fi.xn[2][i]];
                let inside = (0..3)
                    .all(|k| x0[k] >= f.a[k].min(f.b[k]) - r && x0[k] <= f.a[k].max(f.b[k]) + r);
                let q = point_capsule(f, x0);
                if inside && q.distance - skin <= margin {
                    let n = q.normal;
                    let offset = n[0] * x0[0] + n[1] * x0[1] + n[2] * x0[2] - (q.distance - skin);
                    let (i, c, s, w) = (i as u32, c as u32, q.s, 0.0);
                    pairs.push(Pair {
                        i,
                        c,
                        n,
                        offset,
                        s,
                        w,
                    });
                }
            }
        }
        pairs
    }

    fn bits(p: &Pair) -> [u32; 7] {
        let f = Real::to_bits;
        [
            p.i,
            p.c,
            f(p.n[0]),
            f(p.n[1]),
            f(p.n[2]),
            f(p.offset),
            f(p.s),
        ]
    }

    #[test]
    fn tiles_find_the_pairs_of_the_particle_loop_in_its_order() {
        let p = SimParams {
            integrator: Integrator::FastImplicit,
            ..Default::default()
        };
        let d = HulaDancer::default();
        let spec = GarmentSpec::Skirt(SkirtSpec::default());
        let mut sim =
            Simulation::new(&spec, BodyModel::default_adult(), p, &d.pose_at(0.0)).unwrap();
        let h = 1.0 / 60.0;
        for k in 1..=40 {
            sim.step_frame(&d.pose_at(k as f64 * h as f64), h as f64)
                .unwrap();
            if k % 10 != 0 {
                continue;
            }
            let mut fi = std::mem::take(&mut sim.fast);
            let view = sim.view();
            fi.predict(&view, h, k as f64 * h as f64);
            fi.find_pairs(&view, h);
            let plain = plain_pairs(&fi, &view, h);
            assert!(!plain.is_empty(), "frame {k}: no candidates");
            let got: Vec<_> = fi.pairs.iter().map(bits).collect();
            assert_eq!(got, plain.iter().map(bits).collect::<Vec<_>>(), "frame {k}");
            // The tiles did cull: some tile's box misses some active capsule's.
            let culled = fi.tiles.iter().any(|t| {
                view.cap_frames
                    .iter()
                    .zip(view.active_capsules())
                    .any(|(f, &on)| {
                        on && (0..3).any(|a| t.0[a] > f.a[a].max(f.b[a]) + f.ra.max(f.rb) + 0.1)
                    })
            });
            assert!(culled, "frame {k}: every tile met every capsule");
            sim.fast = fi;
        }
    }
}
