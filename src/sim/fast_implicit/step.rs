//! One substep of the local/global solve (see the parent module).

use super::{
    FastImplicit, Pair, CHEBYSHEV_DELAY, CHEBYSHEV_RHO, ITERATIONS, NONE, TOLERANCE, UNSETTLED,
};
use crate::sim::contact::point_capsule;
use crate::sim::world::Simulation;
use crate::sim::{implicit, Real};

/// Advance `sim` by `h`: capsules and pins must already be at the end of the substep.
/// `time` is the end-of-step time (wind).
pub(crate) fn step(sim: &mut Simulation, h: Real, time: f64) {
    if h <= 0.0 {
        return;
    }
    let mut fi = std::mem::take(&mut sim.fast);
    if fi.free.is_empty() {
        // Everything is pinned: nothing to solve.
        sim.fast = fi;
        return;
    }
    let solved = fi
        .ensure_factor(sim.cloth(), &sim.mass, sim.params(), h)
        .is_ok()
        && fi.solve(sim, h, time);
    if solved {
        fi.stats.solves += 1;
        sim.fast = fi;
    } else {
        // No factor, or the iteration did not settle (a violent impact on a thin capsule can
        // make the projected iteration cycle): backward Euler by Newton–CG, with the contacts
        // in its matrix, carries this substep from the untouched start state.
        fi.stats.fallbacks += 1;
        sim.fast = fi;
        implicit::step(sim, h, time);
    }
}

impl FastImplicit {
    /// Returns false (state untouched) when the last iteration still moved a particle more
    /// than [`UNSETTLED`].
    fn solve(&mut self, sim: &mut Simulation, h: Real, time: f64) -> bool {
        self.predict(sim, h, time);
        self.find_pairs(sim, h);
        let rho2 = CHEBYSHEV_RHO * CHEBYSHEV_RHO;
        let mut omega: Real = 1.0;
        let mut last = 0.0;
        for it in 0..ITERATIONS {
            self.global_step(h);
            // Chebyshev: x = ω (x̂ − x_{k−1}) + x_{k−1}.
            omega = match it {
                k if k < CHEBYSHEV_DELAY => 1.0,
                k if k == CHEBYSHEV_DELAY => 2.0 / (2.0 - rho2),
                _ => 4.0 / (4.0 - rho2 * omega),
            };
            last = self.accelerate(omega, it == 0);
            self.project(sim, false);
            self.stats.iterations += 1;
            if last < TOLERANCE {
                break;
            }
        }
        self.stats.last_update = last;
        if last > UNSETTLED {
            return false;
        }
        self.project(sim, true);
        self.friction(sim, h);
        self.finish(sim, h);
        true
    }

    /// Start-of-step state, inertial prediction `y` (the first iterate) and the constant part
    /// of the right-hand side.
    fn predict(&mut self, sim: &Simulation, h: Real, time: f64) {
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

    /// Local step (spring directions at the current iterate) and global solve into `x`.
    fn global_step(&mut self, h: Real) {
        let hh = h * h;
        for a in 0..3 {
            self.rhs[a].copy_from_slice(&self.rhs0[a]);
        }
        let [x, y, z] = &self.x;
        let [rx, ry, rz] = &mut self.rhs;
        for s in 0..self.si.len() {
            let (i, j) = (self.si[s] as usize, self.sj[s] as usize);
            let d = [x[i] - x[j], y[i] - y[j], z[i] - z[j]];
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if len <= 1e-12 {
                continue;
            }
            let w = hh * self.k[s] * self.rest[s] / len;
            let (fi, fj) = (self.slot[i], self.slot[j]);
            if fi != NONE {
                let f = fi as usize;
                rx[f] += w * d[0];
                ry[f] += w * d[1];
                rz[f] += w * d[2];
            }
            if fj != NONE {
                let f = fj as usize;
                rx[f] -= w * d[0];
                ry[f] -= w * d[1];
                rz[f] -= w * d[2];
            }
        }
        let Some(fac) = self.factor.as_mut() else {
            return;
        };
        fac.solve3([rx, ry, rz]);
        for a in 0..3 {
            for (f, &i) in self.free.iter().enumerate() {
                self.x[a][i as usize] = self.rhs[a][f];
            }
        }
    }

    /// Chebyshev blend of the new iterate with the one before last; returns the largest move.
    fn accelerate(&mut self, omega: Real, first: bool) -> Real {
        let mut worst: Real = 0.0;
        for &i in &self.free {
            let i = i as usize;
            let mut d2 = 0.0;
            for a in 0..3 {
                let hat = self.x[a][i];
                let v = if first {
                    hat
                } else {
                    omega * (hat - self.prev2[a][i]) + self.prev2[a][i]
                };
                let d = v - self.prev[a][i];
                d2 += d * d;
                self.prev2[a][i] = self.prev[a][i];
                self.prev[a][i] = v;
                self.x[a][i] = v;
            }
            worst = worst.max(d2);
        }
        worst.sqrt()
    }

    /// Candidate particle–capsule pairs: particles whose start or predicted place lies in an
    /// active capsule's box grown by how far the cloth can move in the step.
    fn find_pairs(&mut self, sim: &Simulation, h: Real) {
        self.pairs.clear();
        let mut travel: Real = 0.0;
        for i in 0..self.x[0].len() {
            let d = [
                self.x[0][i] - self.xn[0][i],
                self.x[1][i] - self.xn[1][i],
                self.x[2][i] - self.xn[2][i],
            ];
            travel = travel.max((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
        }
        let s = sim.state();
        for i in 0..s.x.len() {
            if self.slot[i] == NONE {
                let v = [s.vx[i], s.vy[i], s.vz[i]];
                travel = travel.max(h * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
            }
        }
        let skin = sim.params().collision.thickness;
        let margin = skin + 2.0 * travel + 0.01;
        let active = sim.active_capsules();
        for (c, f) in sim.cap_frames.iter().enumerate() {
            if !active.get(c).copied().unwrap_or(true) {
                continue;
            }
            let r = f.ra.max(f.rb) + margin;
            let lo = [0, 1, 2].map(|k| f.a[k].min(f.b[k]) - r);
            let hi = [0, 1, 2].map(|k| f.a[k].max(f.b[k]) + r);
            let inside = |p: [Real; 3]| (0..3).all(|k| p[k] >= lo[k] && p[k] <= hi[k]);
            for &i in &self.free {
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
                });
            }
        }
        self.stats.last_pairs = self.pairs.len();
    }

    /// Keep candidate particles on the outer side of their contact planes; on the last pass
    /// put any particle still inside a capsule (its curved surface beyond the plane) on it.
    /// The normal correction of the last iteration is each contact's friction budget.
    fn project(&mut self, sim: &Simulation, last: bool) {
        let skin = sim.params().collision.thickness;
        for k in 0..self.pairs.len() {
            let pr = self.pairs[k];
            let i = pr.i as usize;
            let p = [self.x[0][i], self.x[1][i], self.x[2][i]];
            let (gap, n, s) = if last {
                let q = point_capsule(&sim.cap_frames[pr.c as usize], p);
                (skin - q.distance, q.normal, q.s)
            } else {
                let d = pr.n[0] * p[0] + pr.n[1] * p[1] + pr.n[2] * p[2];
                (pr.offset - d, pr.n, pr.s)
            };
            if gap > 0.0 {
                for a in 0..3 {
                    self.x[a][i] += gap * n[a];
                    // The projected place is the iterate Chebyshev continues from.
                    self.prev[a][i] = self.x[a][i];
                    self.normal[a][i] = n[a];
                }
                self.push[i] = if last { self.push[i] + gap } else { gap };
                self.touch[i] = (pr.c, s);
            }
        }
    }

    /// Coulomb friction: slip relative to the moving capsule's surface over the step is
    /// removed up to `μ` times the contact's last normal correction (position-based friction).
    fn friction(&mut self, sim: &Simulation, h: Real) {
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
    fn finish(&mut self, sim: &mut Simulation, h: Real) {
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
