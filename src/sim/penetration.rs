//! Penetration statistics over frames: how deep the cloth went into the body, frame by frame.
//!
//! Each frame gives its deepest particle (the frame's maximum penetration) and how many
//! particles were more than [`DEEP_M`] inside. Frame maxima go into a fixed histogram of
//! 0.1 mm bins (to 0.1 m, the last bin open), so percentiles cost no allocation per frame and
//! are exact to a bin.

use crate::sim::Real;

/// Depth that counts a particle as visibly inside, m.
pub const DEEP_M: Real = 0.005;

/// Histogram bin width, m.
const BIN_M: f64 = 1e-4;
/// Bins (the last one collects everything deeper).
const BINS: usize = 1001;

/// Running penetration statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct PenetrationStats {
    bins: Vec<u64>,
    frames: u64,
    max_m: f64,
    deep_particle_frames: u64,
    deep_frames: u64,
}

impl Default for PenetrationStats {
    fn default() -> Self {
        PenetrationStats {
            bins: vec![0; BINS],
            frames: 0,
            max_m: 0.0,
            deep_particle_frames: 0,
            deep_frames: 0,
        }
    }
}

/// A summary of [`PenetrationStats`].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct PenetrationSummary {
    /// Frames recorded.
    pub frames: u64,
    /// Median of the per-frame maximum penetration, m (upper edge of its 0.1 mm bin).
    pub p50_m: f64,
    /// 99th percentile of the per-frame maximum, m (upper edge of its bin).
    pub p99_m: f64,
    /// Largest per-frame maximum, m (exact).
    pub max_m: f64,
    /// Sum over frames of the particles deeper than 5 mm.
    pub particle_frames_over_5mm: u64,
    /// Frames whose maximum is deeper than 5 mm.
    pub frames_over_5mm: u64,
}

impl PenetrationStats {
    /// Record one frame's per-particle penetration depths (m).
    pub fn record(&mut self, penetration: &[Real]) {
        let mut max: Real = 0.0;
        let mut deep = 0u64;
        for &p in penetration {
            max = max.max(p);
            deep += (p > DEEP_M) as u64;
        }
        let m = max as f64;
        // A hair below the edge: f32 depths converted to f64 must not spill into the next bin.
        let bin = (((m / BIN_M) - 1e-6).ceil().max(0.0) as usize).min(BINS - 1);
        self.bins[bin] += 1;
        self.frames += 1;
        self.max_m = self.max_m.max(m);
        self.deep_particle_frames += deep;
        self.deep_frames += (deep > 0) as u64;
    }

    /// The `q`-quantile (0..=1) of the per-frame maximum, m: the upper edge of the bin that
    /// holds it (exact maximum for the open last bin).
    pub fn quantile(&self, q: f64) -> f64 {
        if self.frames == 0 {
            return 0.0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.frames as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (i, &c) in self.bins.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return if i == BINS - 1 {
                    self.max_m
                } else {
                    (i as f64 * BIN_M).min(self.max_m)
                };
            }
        }
        self.max_m
    }

    /// The summary so far.
    pub fn summary(&self) -> PenetrationSummary {
        PenetrationSummary {
            frames: self.frames,
            p50_m: self.quantile(0.5),
            p99_m: self.quantile(0.99),
            max_m: self.max_m,
            particle_frames_over_5mm: self.deep_particle_frames,
            frames_over_5mm: self.deep_frames,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_known_frames() {
        let mut s = PenetrationStats::default();
        // 100 frames with maxima 0.1, 0.2, ..., 10 mm; frame k has k particles at its maximum.
        for k in 1..=100 {
            let depth = k as Real * 1e-4;
            let mut pen = vec![0.0; 120];
            pen[..k].iter_mut().for_each(|p| *p = depth);
            s.record(&pen);
        }
        let r = s.summary();
        assert_eq!(r.frames, 100);
        assert!((r.p50_m - 0.005).abs() < 1e-6, "{r:?}");
        assert!((r.p99_m - 0.0099).abs() < 1e-6, "{r:?}");
        assert!((r.max_m - 0.010).abs() < 1e-7);
        // Frames 51..=100 are deeper than 5 mm, with k particles each.
        assert_eq!(r.frames_over_5mm, 50);
        assert_eq!(r.particle_frames_over_5mm, (51..=100).sum::<u64>());
        assert_eq!(PenetrationStats::default().summary().p99_m, 0.0);
    }

    #[test]
    fn deep_frames_land_in_the_open_bin_with_their_exact_maximum() {
        let mut s = PenetrationStats::default();
        s.record(&[0.0, 0.5]);
        assert_eq!(s.quantile(1.0), 0.5);
    }
}
