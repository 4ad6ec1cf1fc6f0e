//! Driving the simulation: each sample pushed through the [`Driver`](crate::app::Driver)
//! (frames skipped when the machine cannot keep up, see [`Pacer`](super::pacing::Pacer)),
//! and the last pose held once input stops, so the cloth settles.

use std::time::{Duration, Instant};

use log::{info, warn};

use super::pacing::wall_now;
use super::transport::{Outlet, Transport};
use super::Node;
use crate::skeleton::filter::{FilterOutcome, RawSample};

/// Input silent this long (wall time) counts as stopped: the cloth settles on the last pose.
pub const INPUT_TIMEOUT: Duration = Duration::from_millis(250);

impl<T: Transport, O: Outlet> Node<T, O> {
    /// Pushes one sample, publishing the frames it completes.
    pub(super) fn step_sample(&mut self, sample: &RawSample) {
        let Node {
            driver,
            out,
            outlet,
            pacer,
            ..
        } = self;
        out.sample_received = Instant::now();
        let started = Instant::now();
        let frames_before = out.frames;
        let outcome = if !driver.paused() && pacer.should_skip(sample.time, driver.period()) {
            // Too far behind to catch up in time: take the sample without stepping the
            // frames in between (the frame clock restarts at it).
            driver.set_paused(true);
            let outcome = driver.push(sample, &mut |e, s| out.emit(outlet, e, s));
            driver.set_paused(false);
            if matches!(outcome, FilterOutcome::Reset(_)) {
                driver.reset(&mut |e, s| out.emit(outlet, e, s));
            }
            pacer.next_frame = Some(driver.next_frame_time());
            outcome
        } else {
            driver.push(sample, &mut |e, s| out.emit(outlet, e, s))
        };
        out.step_s = started.elapsed().as_secs_f64();
        self.after_frames(frames_before, self.out.step_s);
        if !matches!(outcome, FilterOutcome::Rejected(_)) {
            self.inputs.last_input = Instant::now();
            self.inputs.last_input_stamp = Some(sample.time);
        }
        self.log_filter();
    }

    /// Counts the frames made since `frames_before` (in `wall_s`) into the pacer.
    fn after_frames(&mut self, frames_before: u64, wall_s: f64) {
        self.pacer.record(self.out.frames - frames_before, wall_s);
        if self.out.frames > frames_before {
            if let Some(e) = self.out.last_event {
                self.pacer.next_frame = Some(e.time + self.driver.period());
            }
        }
    }

    /// The filter's periodic report: a warning with rejections, news without.
    fn log_filter(&mut self) {
        if let Some(line) = self.driver.filter_mut().log_line(wall_now()) {
            let rejected = self.driver.stats().rejected;
            if rejected > self.rejected_at_last_log {
                warn!("{line}");
            } else {
                info!("{line}");
            }
            self.rejected_at_last_log = rejected;
        }
    }

    /// When [`hold_if_stopped`](Self::hold_if_stopped) next has work: when the input counts
    /// as stopped, then every frame. `None` before any input.
    pub(super) fn hold_wake(&self, turn: Instant) -> Option<Instant> {
        self.inputs.last_input_stamp?;
        let stops = self.inputs.last_input + INPUT_TIMEOUT;
        Some(if turn < stops {
            stops
        } else {
            turn + Duration::from_secs_f64(self.driver.period())
        })
    }

    /// Input stopped: settles on the last pose, in stamp time advanced by the wall clock (or
    /// up to /clock with use_sim_time: a paused simulation clock holds the cloth too).
    pub(super) fn hold_if_stopped(&mut self) {
        let elapsed = self.inputs.last_input.elapsed();
        let Some(stamp) = self.inputs.last_input_stamp else {
            return;
        };
        if elapsed < INPUT_TIMEOUT {
            return;
        }
        let until = match (self.config.use_sim_time, self.inputs.clock) {
            (true, c) => c.unwrap_or(stamp),
            (false, _) => stamp + self.inputs.last_input.elapsed().as_secs_f64(),
        };
        let until = self.pacer.hold_until(until, self.driver.period());
        let Node {
            driver,
            out,
            outlet,
            ..
        } = self;
        out.sample_received = Instant::now();
        let (started, frames_before) = (Instant::now(), out.frames);
        driver.hold(until, &mut |e, s| out.emit(outlet, e, s));
        self.after_frames(frames_before, started.elapsed().as_secs_f64());
    }
}
