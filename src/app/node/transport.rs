//! DDS behind two small traits: what the node takes in and answers ([`Transport`]: inputs,
//! parameters, services, `/rosout`) and what it publishes ([`Outlet`]). The node's logic
//! sees only these, so it runs the same on RustDDS ([`super::dds`]) and on the in-memory
//! fake of its unit tests ([`super::fake`]).

use std::time::Instant;

use log::Level;

use crate::ros::dds::parameters::{ParameterValue, ParameterValues};
use crate::ros::dds::qos::PublishOutcome;
use crate::ros::dds::services::{ControlRequest, Reply};
use crate::ros::msgs::cloth_sim::Skeleton;
use crate::ros::msgs::diagnostic_msgs::DiagnosticArray;
use crate::ros::msgs::rosgraph_msgs::Clock;
use crate::ros::msgs::sensor_msgs::PointCloud2;
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::ros::msgs::visualization_msgs::MarkerArray;

use super::NodeError;

/// One message taken from a subscription: `None` when nothing is waiting, `Some(Err)` with
/// the reason when a message could not be decoded.
pub type Taken<M> = Option<Result<M, String>>;

/// The inputs a configuration reads: only those are subscribed, so the graph shows no
/// reader that nothing reads.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InputNeeds {
    /// `/tf` and `/tf_static` (skeleton from TF, or a Skeleton placed through TF). Once
    /// subscribed they stay.
    pub tf: bool,
    /// The Skeleton topic's name (`skeleton.topic`), while `skeleton.source` is `topic`.
    pub skeleton: Option<String>,
    /// `/clock`, while `use_sim_time` is true.
    pub clock: bool,
}

/// What the node takes from DDS, and the services it answers.
pub trait Transport {
    /// Subscribes what `needs` asks for and drops the readers it no longer asks for.
    fn subscribe(&mut self, needs: &InputNeeds) -> Result<(), NodeError>;
    /// The next `/tf` (or, with `is_static`, `/tf_static`) message.
    fn take_tf(&mut self, is_static: bool) -> Taken<TFMessage>;
    /// The next Skeleton message.
    fn take_skeleton(&mut self) -> Taken<Skeleton>;
    /// The next `/clock` message.
    fn take_clock(&mut self) -> Taken<Clock>;
    /// Answers pending parameter requests; returns the names whose value changed since the
    /// last poll (from requests, or from [`set_parameters`](Self::set_parameters)).
    fn poll_parameters(&mut self) -> Vec<String>;
    /// The parameters' current values.
    fn parameters(&self) -> &ParameterValues;
    /// Sets parameters from the node itself, all or nothing, with the checks a remote set
    /// gets; the names come back from the next poll.
    fn set_parameters(&mut self, values: Vec<(String, ParameterValue)>) -> Result<(), String>;
    /// Hands each pending `~/reset` and `~/pause` request to `handle` and sends its reply.
    fn poll_control(&mut self, handle: &mut dyn FnMut(ControlRequest) -> Reply);
    /// Publishes one log line on `/rosout`.
    fn rosout(&mut self, level: Level, text: &str);
    /// Sleeps until `until`, or less when a message or request arrives on any reader or
    /// service (returns at once when the last poll of a service stopped at its bound).
    fn wait(&mut self, until: Instant);
}

/// Counters of what an [`Outlet`] could not deliver.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OutletCounts {
    /// Clouds dropped on a full reliable window.
    pub points_dropped: u64,
    /// Marker arrays dropped on a full reliable window.
    pub markers_dropped: u64,
    /// Clouds and marker arrays DDS refused for another reason.
    pub failed: u64,
}

/// What the node publishes. No method waits on a peer.
pub trait Outlet {
    /// `cloth/points`.
    fn publish_points(&mut self, cloud: PointCloud2) -> PublishOutcome;
    /// `cloth/markers`.
    fn publish_markers(&mut self, markers: MarkerArray) -> PublishOutcome;
    /// `/diagnostics`.
    fn publish_diagnostics(&mut self, diagnostics: DiagnosticArray);
    /// `/tf` (the demo's and a BVH clip's joints).
    fn publish_tf(&mut self, tf: TFMessage);
    /// What could not be delivered so far.
    fn counts(&self) -> OutletCounts;
}
