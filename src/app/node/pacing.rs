//! Pacing: the node's clock, the latency of its clouds, and the [`Pacer`] that keeps it
//! real-time on a machine too slow for the configured rate.

use std::time::{SystemTime, UNIX_EPOCH};

/// Wall time one push may spend catching up on frames before the frames are skipped, s.
pub const CATCH_UP_BUDGET_S: f64 = 0.05;

/// Seconds since the epoch, by the system clock.
pub fn wall_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Latency of published clouds: from the wall instant the sample that completed the frame
/// was received (or generated) to the cloud handed to DDS.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Latency {
    /// Clouds measured.
    pub count: u64,
    /// Sum of their latencies, s.
    pub sum_s: f64,
    /// The largest, s.
    pub max_s: f64,
}

impl Latency {
    /// Counts one cloud's latency.
    pub fn add(&mut self, s: f64) {
        self.count += 1;
        self.sum_s += s;
        self.max_s = self.max_s.max(s);
    }

    /// What was counted since the last take, and a fresh start.
    pub fn take(&mut self) -> Latency {
        std::mem::take(self)
    }

    /// Mean latency, s (0 with nothing counted).
    pub fn mean_s(&self) -> f64 {
        self.sum_s / self.count.max(1) as f64
    }
}

/// Keeps the node real-time on a machine too slow for the configured rate: when the frames
/// due for a sample would cost more than [`CATCH_UP_BUDGET_S`] of wall time, they are
/// skipped (counted) instead of stepped, so the loop never falls into a catch-up spiral and
/// the services stay responsive. Never triggers while a frame costs less than its period.
#[derive(Clone, Debug, Default)]
pub struct Pacer {
    /// Wall time of one frame, s (moving average).
    pub frame_cost_s: f64,
    /// Stamp time of the next frame the driver will step.
    pub next_frame: Option<f64>,
    /// The previous sample was skipped: the next one is stepped whatever it costs.
    skipped_last: bool,
    /// Frames skipped so far.
    pub frames_skipped: u64,
}

impl Pacer {
    /// Whether the frames due up to `sample_time` (frames of `period` s) should be skipped;
    /// counts them if so.
    pub fn should_skip(&mut self, sample_time: f64, period: f64) -> bool {
        let Some(next) = self.next_frame else {
            return false;
        };
        if std::mem::take(&mut self.skipped_last) {
            return false;
        }
        let due = ((sample_time - next) / period).floor() + 1.0;
        if due > 1.0 && due * self.frame_cost_s > CATCH_UP_BUDGET_S {
            self.skipped_last = true;
            self.frames_skipped += due as u64;
            return true;
        }
        false
    }

    /// Records that `frames` frames took `wall_s` of wall time.
    pub fn record(&mut self, frames: u64, wall_s: f64) {
        if frames == 0 {
            return;
        }
        let cost = wall_s / frames as f64;
        self.frame_cost_s = if self.frame_cost_s == 0.0 {
            cost
        } else {
            0.8 * self.frame_cost_s + 0.2 * cost
        };
    }

    /// `until` limited to the frames that fit the catch-up budget.
    pub fn hold_until(&self, until: f64, period: f64) -> f64 {
        match self.next_frame {
            Some(next) if self.frame_cost_s > 0.0 => {
                let frames = (CATCH_UP_BUDGET_S / self.frame_cost_s).floor().max(1.0);
                until.min(next + (frames - 0.5) * period)
            }
            _ => until,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD: f64 = 1.0 / 60.0;

    #[test]
    fn a_fast_frame_never_skips_however_late_the_sample() {
        let mut p = Pacer {
            frame_cost_s: 1e-4,
            next_frame: Some(10.0),
            ..Pacer::default()
        };
        // 100 frames due at 0.1 ms each: 10 ms, within the 50 ms budget.
        assert!(!p.should_skip(10.0 + 99.5 * PERIOD, PERIOD));
        assert_eq!(p.frames_skipped, 0);
    }

    #[test]
    fn frames_over_the_budget_are_skipped_and_counted_then_the_next_sample_steps() {
        let mut p = Pacer {
            frame_cost_s: 0.01,
            next_frame: Some(10.0),
            ..Pacer::default()
        };
        // 6 frames due (floor(5.5) + 1) at 10 ms: 60 ms > 50 ms.
        assert!(p.should_skip(10.0 + 5.5 * PERIOD, PERIOD));
        assert_eq!(p.frames_skipped, 6);
        // The sample after a skip is stepped whatever it costs.
        assert!(!p.should_skip(10.0 + 20.0 * PERIOD, PERIOD));
        assert_eq!(p.frames_skipped, 6);
        // 4 frames at 10 ms fit the budget: stepped.
        assert!(!p.should_skip(10.0 + 3.5 * PERIOD, PERIOD));
    }

    #[test]
    fn one_due_frame_is_always_stepped_and_nothing_skips_before_the_first_frame() {
        let mut p = Pacer {
            frame_cost_s: 1.0,
            next_frame: Some(10.0),
            ..Pacer::default()
        };
        assert!(!p.should_skip(10.0 + 0.5 * PERIOD, PERIOD));
        let mut fresh = Pacer {
            frame_cost_s: 1.0,
            ..Pacer::default()
        };
        assert!(!fresh.should_skip(1e6, PERIOD));
    }

    #[test]
    fn frame_cost_is_a_moving_average_of_recorded_pushes() {
        let mut p = Pacer::default();
        p.record(0, 5.0);
        assert_eq!(p.frame_cost_s, 0.0, "a push without frames says nothing");
        p.record(4, 0.04);
        assert!((p.frame_cost_s - 0.01).abs() < 1e-12);
        p.record(1, 0.02);
        assert!((p.frame_cost_s - (0.8 * 0.01 + 0.2 * 0.02)).abs() < 1e-12);
    }

    #[test]
    fn hold_is_limited_to_the_frames_the_budget_holds() {
        let p = Pacer {
            frame_cost_s: 0.01,
            next_frame: Some(10.0),
            ..Pacer::default()
        };
        // 5 frames fit: up to the middle of the fifth period.
        assert!((p.hold_until(20.0, PERIOD) - (10.0 + 4.5 * PERIOD)).abs() < 1e-12);
        assert_eq!(p.hold_until(10.01, PERIOD), 10.01);
        // A frame over the whole budget still gets one frame.
        let slow = Pacer {
            frame_cost_s: 1.0,
            ..p.clone()
        };
        assert!((slow.hold_until(20.0, PERIOD) - (10.0 + 0.5 * PERIOD)).abs() < 1e-12);
        assert_eq!(Pacer::default().hold_until(20.0, PERIOD), 20.0);
    }

    #[test]
    fn latency_take_reports_and_restarts() {
        let mut l = Latency::default();
        l.add(0.002);
        l.add(0.004);
        let t = l.take();
        assert_eq!((t.count, t.max_s), (2, 0.004));
        assert!((t.mean_s() - 0.003).abs() < 1e-12);
        assert_eq!(l, Latency::default());
        assert_eq!(l.mean_s(), 0.0);
    }
}
