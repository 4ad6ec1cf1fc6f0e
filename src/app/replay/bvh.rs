//! A BVH input: one sample per frame of the file, stamped from 0 s, through the same stages
//! as a bag (drive, write, summarise).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use super::drive::Run;
use super::summary::{finish, InputCounts};
use super::{ReplayConfig, ReplayError, ReplayHooks, ReplaySummary};
use crate::app::clip::ClipSource;

/// Replays a BVH file.
pub(super) fn replay_bvh(
    input: &Path,
    output: &Path,
    config: &ReplayConfig,
    hooks: ReplayHooks<'_>,
) -> Result<ReplaySummary, ReplayError> {
    let start = Instant::now();
    let ReplayHooks {
        cancel,
        mut progress,
    } = hooks;
    let cancelled = || cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed));
    let clip = ClipSource::open(input, config.bvh, &config.skeleton.naming)?;
    let mut run = Run::start(output, config)?;
    let dt = clip.clip().frame_time();
    let n = clip.frames();
    for k in 0..n {
        if cancelled() {
            return Err(ReplayError::Cancelled);
        }
        let t = k as f64 * dt;
        run.push(&clip.sample(t, t))?;
        if let Some(p) = progress.as_deref_mut() {
            if k % 64 == 0 {
                p(&super::Progress {
                    done_s: t,
                    total_s: clip.clip().duration(),
                    frames: run.driver.stats().frames,
                    wall_s: start.elapsed().as_secs_f64(),
                });
            }
        }
    }
    run.settle(config, &cancelled)?;
    if run.driver.sim().is_none() {
        return Err(ReplayError::NoFrames {
            path: input.to_path_buf(),
            samples: run.driver.stats().samples,
            why: run.driver.filter().stats().describe(),
        });
    }
    let counts = InputCounts {
        storage: "bvh",
        source: "bvh",
        preset: clip.preset().name(),
        input_messages: BTreeMap::from([("bvh_frames".to_string(), n as u64)]),
        decode_errors: 0,
        skeleton_errors: 0,
        tf: Default::default(),
        input_duration_s: clip.clip().duration(),
    };
    finish(input, output, config, run, start, counts)
}
