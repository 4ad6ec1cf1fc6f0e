//! A BVH file as a skeleton source: its joints named by a [`FrameNaming`] (the configured
//! preset, or the one preset whose frames the file has), sampled at any time into
//! [`RawSample`]s for the [`super::Driver`] and into joint transforms for `/tf`.
//!
//! `cloth_replay CLIP.bvh` samples it at the file's own frames; the node (`skeleton.source:
//! bvh`) plays it in a loop at its frame rate and publishes its joints on `/tf`.

use std::collections::HashSet;
use std::path::Path;

use crate::skeleton::bvh::{BvhClip, BvhError, BvhOptions};
use crate::skeleton::filter::RawSample;
use crate::skeleton::naming::{FrameNaming, FrameTransform, Preset};
use crate::skeleton::Joint;

/// A BVH file that cannot drive the body.
#[derive(Debug, thiserror::Error)]
pub enum ClipError {
    /// The file cannot be read.
    #[error("{path}: cannot read it: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The file is damaged or unsupported.
    #[error("{path}: {source}")]
    Bvh {
        /// The file.
        path: String,
        /// Where and what.
        source: BvhError,
    },
    /// No naming finds the essential joints in the file.
    #[error("{path}: {what}")]
    Naming {
        /// The file.
        path: String,
        /// Which joints are missing.
        what: String,
    },
}

/// A BVH clip with the naming that reads it.
#[derive(Clone, Debug)]
pub struct ClipSource {
    clip: BvhClip,
    naming: FrameNaming,
}

impl ClipSource {
    /// Reads `path` with `options`. `naming` is kept if the file has its essential frames;
    /// otherwise (or for [`Preset::Auto`]) the one preset (same prefix and suffix) whose
    /// frames the file has is used.
    pub fn open(
        path: &Path,
        options: BvhOptions,
        naming: &FrameNaming,
    ) -> Result<ClipSource, ClipError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ClipError::Io {
            path: p.clone(),
            source,
        })?;
        let clip = BvhClip::from_text(&text, options).map_err(|source| ClipError::Bvh {
            path: p.clone(),
            source,
        })?;
        let names: HashSet<&str> = clip.joint_names().collect();
        let naming = naming
            .fit(|f| names.contains(f))
            .map_err(|what| ClipError::Naming { path: p, what })?;
        Ok(ClipSource { clip, naming })
    }

    /// The clip.
    pub fn clip(&self) -> &BvhClip {
        &self.clip
    }

    /// The naming in use.
    pub fn naming(&self) -> &FrameNaming {
        &self.naming
    }

    /// Number of frames of the file.
    pub fn frames(&self) -> usize {
        self.clip.bvh().frames()
    }

    /// The sample at `t` s into the clip, stamped `stamp`.
    pub fn sample(&self, t: f64, stamp: f64) -> RawSample {
        let tf = self.clip.transforms_at(t);
        let positions = self.naming.resolve(|f| tf.get(f).copied());
        RawSample::from_positions(stamp, &positions)
    }

    /// Every joint of the file at `t` s into the clip, as (frame name, transform in the fixed
    /// frame).
    pub fn transforms(&self, t: f64) -> Vec<(String, FrameTransform)> {
        let tf = self.clip.transforms_at(t);
        self.clip
            .joint_names()
            .map(|n| (n.to_string(), tf[n]))
            .collect()
    }

    /// The canonical joints the naming reads directly, with their frames.
    pub fn joint_frames(&self) -> Vec<(Joint, &str)> {
        Joint::ALL
            .iter()
            .filter_map(|j| self.naming.direct_frame(*j).map(|f| (*j, f)))
            .collect()
    }

    /// The preset in use.
    pub fn preset(&self) -> Preset {
        self.naming.preset()
    }
}
