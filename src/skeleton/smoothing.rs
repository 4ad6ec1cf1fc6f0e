//! The one-euro filter (Casiez, Roussel and Vogel, CHI 2012) on joint positions: a low-pass
//! whose cut-off rises with the joint's speed, so a still joint's jitter is smoothed away and a
//! fast one is followed without lag.
//!
//! Per joint, with the sample interval `Tₑ`: the speed `ẋ = (x − x̂₋₁)/Tₑ` is low-passed at
//! `d_cutoff`; the cut-off is `f_c = min_cutoff + β·|ẋ̂|`; the position is low-passed at `f_c`.
//! A low-pass at `f` blends by `α = 1/(1 + τ/Tₑ)`, `τ = 1/(2πf)`. The speed is the 3-D norm,
//! so all three axes of a joint share one cut-off.
//!
//! Cut-offs (`skeleton.smoothing_min_cutoff`, `skeleton.smoothing_beta`): the defaults,
//! 1 Hz and 0.5 s/m, smooth a pose estimator's centimetre jitter at 30 Hz while a joint
//! moving at 1 m/s already gets a 1.5 Hz cut-off and one at 4 m/s 3 Hz; `d_cutoff` is 1 Hz as
//! in the paper.

use super::{Pose, JOINT_COUNT};

/// Cut-offs of the filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneEuroParams {
    /// Cut-off of a still joint, Hz.
    pub min_cutoff: f64,
    /// Cut-off increase per unit speed, (Hz) per (m/s).
    pub beta: f64,
    /// Cut-off of the speed estimate, Hz.
    pub d_cutoff: f64,
}

impl Default for OneEuroParams {
    fn default() -> Self {
        OneEuroParams {
            min_cutoff: 1.0,
            beta: 0.5,
            d_cutoff: 1.0,
        }
    }
}

fn alpha(cutoff: f64, te: f64) -> f64 {
    let tau = 1.0 / (std::f64::consts::TAU * cutoff);
    1.0 / (1.0 + tau / te)
}

/// Per joint: last filtered position and speed.
type JointState = [[f64; 3]; JOINT_COUNT];

/// The filter over every joint of a pose.
#[derive(Clone, Debug)]
pub struct OneEuro {
    params: OneEuroParams,
    last: Option<(f64, JointState, JointState)>,
}

impl OneEuro {
    /// A filter with these cut-offs.
    pub fn new(params: OneEuroParams) -> Self {
        OneEuro { params, last: None }
    }

    /// Forget the past (after a reset: the next pose passes unchanged).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// Filters `pose` in place (its time must increase; a repeated or backward time restarts).
    pub fn apply(&mut self, pose: &mut Pose) {
        let p = self.params;
        let mut x = [[0.0f64; 3]; JOINT_COUNT];
        for (o, q) in x.iter_mut().zip(pose.positions.iter()) {
            *o = [q[0] as f64, q[1] as f64, q[2] as f64];
        }
        let Some((t0, prev, dprev)) = self.last else {
            self.last = Some((pose.time, x, [[0.0; 3]; JOINT_COUNT]));
            return;
        };
        let te = pose.time - t0;
        if !(te > 0.0 && te.is_finite()) {
            self.last = Some((pose.time, x, [[0.0; 3]; JOINT_COUNT]));
            return;
        }
        let ad = alpha(p.d_cutoff, te);
        let mut out = x;
        let mut dout = dprev;
        for j in 0..JOINT_COUNT {
            let mut speed2 = 0.0;
            for k in 0..3 {
                let dx = (x[j][k] - prev[j][k]) / te;
                dout[j][k] = dprev[j][k] + ad * (dx - dprev[j][k]);
                speed2 += dout[j][k] * dout[j][k];
            }
            let a = alpha(p.min_cutoff + p.beta * speed2.sqrt(), te);
            for k in 0..3 {
                out[j][k] = prev[j][k] + a * (x[j][k] - prev[j][k]);
            }
        }
        for (q, o) in pose.positions.iter_mut().zip(out.iter()) {
            *q = [o[0] as f32, o[1] as f32, o[2] as f32];
        }
        self.last = Some((pose.time, out, dout));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(t: f64, x: f32) -> Pose {
        Pose {
            time: t,
            positions: [[x, 0.0, 1.0]; JOINT_COUNT],
        }
    }

    #[test]
    fn a_still_joint_is_a_first_order_low_pass_at_min_cutoff() {
        // beta = 0: a plain exponential filter, alpha = 1/(1 + 1/(2π·1 Hz·(1/30 s))).
        let mut f = OneEuro::new(OneEuroParams {
            beta: 0.0,
            ..Default::default()
        });
        let mut p = pose(0.0, 0.0);
        f.apply(&mut p);
        let mut q = pose(1.0 / 30.0, 1.0);
        f.apply(&mut q);
        let a = 1.0 / (1.0 + 30.0 / std::f64::consts::TAU);
        assert!(
            (q.positions[0][0] as f64 - a).abs() < 1e-6,
            "{:?}",
            q.positions[0]
        );
        assert_eq!(q.positions[0][2], 1.0, "a constant stays");
    }

    #[test]
    fn a_fast_joint_gets_a_higher_cutoff_and_less_lag() {
        let run = |beta: f64| {
            let mut f = OneEuro::new(OneEuroParams {
                beta,
                ..Default::default()
            });
            let mut last = 0.0;
            for k in 0..30 {
                // 2 m/s ramp at 30 Hz.
                let t = k as f64 / 30.0;
                let mut p = pose(t, (2.0 * t) as f32);
                f.apply(&mut p);
                last = 2.0 * t - p.positions[0][0] as f64;
            }
            last
        };
        let (lag_slow, lag_fast) = (run(0.0), run(0.5));
        assert!(lag_fast < 0.5 * lag_slow, "{lag_fast} vs {lag_slow}");
    }
}
