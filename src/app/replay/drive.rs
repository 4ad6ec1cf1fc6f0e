//! Stage "drive": samples through the node's [`Driver`], each completed frame handed on at
//! once (stages "write" and "encode"); then, with `--settle`, the last pose held.

use std::path::Path;

use super::encode::Encoder;
use super::write::{open_output, Sink};
use super::{ReplayConfig, ReplayError};
use crate::app::driver::Driver;
use crate::app::output::OutputBuilder;
use crate::bag::BackgroundWriter;
use crate::skeleton::filter::RawSample;

/// The simulation and the output it is written to.
pub(super) struct Run {
    pub driver: Driver,
    pub sink: Sink,
    /// The output, encoded and written on threads of their own while the simulation goes on.
    pub encoder: Encoder,
    diag_name: String,
    first_sample: Option<f64>,
    last_sample: f64,
}

impl Run {
    /// The driver of `config`, and the output (a temporary until finished: any error from
    /// here on removes it).
    pub fn start(output: &Path, config: &ReplayConfig) -> Result<Run, ReplayError> {
        let driver = Driver::new(config.driver.clone())?;
        let mut out = OutputBuilder::new(config.skeleton.fixed_frame.clone());
        out.set_texture(config.texture.load()?);
        let (writer, ids) = open_output(output, config)?;
        Ok(Run {
            driver,
            sink: Sink::new(config),
            encoder: Encoder::spawn(out, BackgroundWriter::spawn(writer)?, ids)?,
            diag_name: format!("{}: cloth", config.node_fqn),
            first_sample: None,
            last_sample: 0.0,
        })
    }

    /// Pushes one sample and writes the frames it completes.
    pub fn push(&mut self, sample: &RawSample) -> Result<(), ReplayError> {
        if sample.time.is_finite() {
            self.first_sample.get_or_insert(sample.time);
            self.last_sample = sample.time;
        }
        let sink = &mut self.sink;
        self.driver.push(sample, &mut |e, s| sink.emit(e, s));
        self.flush()
    }

    fn flush(&mut self) -> Result<(), ReplayError> {
        let (driver, encoder) = (&self.driver, &mut self.encoder);
        self.sink.flush(driver, encoder, &self.diag_name)
    }

    /// Seconds between the first and the last finite sample stamp.
    pub fn input_duration_s(&self) -> f64 {
        self.first_sample.map_or(0.0, |f| self.last_sample - f)
    }

    /// Keeps simulating on the last pose for `config.settle_s` (hold() steps at most a second
    /// per call).
    pub fn settle(
        &mut self,
        config: &ReplayConfig,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<(), ReplayError> {
        if config.settle_s <= 0.0 || self.driver.sim().is_none() {
            return Ok(());
        }
        let until = self.sink.last + config.settle_s;
        for _ in 0..(config.settle_s.ceil() as usize + 2) {
            if cancelled() {
                return Err(ReplayError::Cancelled);
            }
            let before = self.driver.stats().frames;
            let sink = &mut self.sink;
            self.driver.hold(until, &mut |e, s| sink.emit(e, s));
            self.flush()?;
            if self.driver.stats().frames == before {
                break;
            }
        }
        Ok(())
    }
}
