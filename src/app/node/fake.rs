//! An in-memory [`Transport`] and [`Outlet`]: what a test queues is what the node takes, what
//! the node publishes is kept for the test to read. Parameter requests go through a real
//! [`ParameterStore`], so they are checked exactly as the DDS parameter services check them.

use std::collections::VecDeque;
use std::time::Instant;

use log::Level;

use super::transport::{InputNeeds, Outlet, OutletCounts, Taken, Transport};
use super::NodeError;
use crate::ros::dds::parameters::{ParameterStore, ParameterValue, ParameterValues};
use crate::ros::dds::qos::PublishOutcome;
use crate::ros::dds::services::{ControlRequest, Reply};
use crate::ros::msgs::cloth_sim::Skeleton;
use crate::ros::msgs::diagnostic_msgs::DiagnosticArray;
use crate::ros::msgs::rosgraph_msgs::Clock;
use crate::ros::msgs::sensor_msgs::PointCloud2;
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::ros::msgs::visualization_msgs::MarkerArray;

/// The node's inputs and services, in memory.
pub struct FakeTransport {
    store: ParameterStore,
    /// What the node subscribes now (`None` before its first [`Transport::subscribe`]).
    pub needs: Option<InputNeeds>,
    /// `/tf` messages waiting (decoding errors as `Err`).
    pub tf: VecDeque<Result<TFMessage, String>>,
    /// `/tf_static` messages waiting.
    pub tf_static: VecDeque<Result<TFMessage, String>>,
    /// Skeleton messages waiting.
    pub skeleton: VecDeque<Result<Skeleton, String>>,
    /// `/clock` messages waiting.
    pub clock: VecDeque<Result<Clock, String>>,
    /// Remote parameter sets waiting, each all or nothing (as `set_parameters_atomically`).
    pub parameter_requests: VecDeque<Vec<(String, ParameterValue)>>,
    /// The answers to the parameter requests, in order.
    pub parameter_results: Vec<Result<(), String>>,
    /// `~/reset` and `~/pause` requests waiting.
    pub control_requests: VecDeque<ControlRequest>,
    /// The replies, with their requests, in order.
    pub control_replies: Vec<(ControlRequest, Reply)>,
    /// Lines published on `/rosout`.
    pub rosout_lines: Vec<(Level, String)>,
}

impl FakeTransport {
    /// Nothing waiting, parameters in `store`.
    pub fn new(store: ParameterStore) -> Self {
        FakeTransport {
            store,
            needs: None,
            tf: VecDeque::new(),
            tf_static: VecDeque::new(),
            skeleton: VecDeque::new(),
            clock: VecDeque::new(),
            parameter_requests: VecDeque::new(),
            parameter_results: Vec::new(),
            control_requests: VecDeque::new(),
            control_replies: Vec::new(),
            rosout_lines: Vec::new(),
        }
    }

    fn subscribed<M>(queue: &mut VecDeque<Result<M, String>>, on: bool) -> Taken<M> {
        // A reader the node has not made receives nothing.
        if on {
            queue.pop_front()
        } else {
            None
        }
    }
}

impl Transport for FakeTransport {
    fn subscribe(&mut self, needs: &InputNeeds) -> Result<(), NodeError> {
        // As the DDS readers: /tf stays once subscribed.
        let tf = needs.tf || self.needs.as_ref().is_some_and(|n| n.tf);
        self.needs = Some(InputNeeds {
            tf,
            ..needs.clone()
        });
        Ok(())
    }

    fn take_tf(&mut self, is_static: bool) -> Taken<TFMessage> {
        let on = self.needs.as_ref().is_some_and(|n| n.tf);
        let queue = if is_static {
            &mut self.tf_static
        } else {
            &mut self.tf
        };
        Self::subscribed(queue, on)
    }

    fn take_skeleton(&mut self) -> Taken<Skeleton> {
        let on = self.needs.as_ref().is_some_and(|n| n.skeleton.is_some());
        Self::subscribed(&mut self.skeleton, on)
    }

    fn take_clock(&mut self) -> Taken<Clock> {
        let on = self.needs.as_ref().is_some_and(|n| n.clock);
        Self::subscribed(&mut self.clock, on)
    }

    fn poll_parameters(&mut self) -> Vec<String> {
        while let Some(request) = self.parameter_requests.pop_front() {
            let result = self.store.set_all(request).map(|_| ());
            self.parameter_results.push(result);
        }
        self.store.take_changed()
    }

    fn parameters(&self) -> &ParameterValues {
        self.store.values()
    }

    fn set_parameters(&mut self, values: Vec<(String, ParameterValue)>) -> Result<(), String> {
        self.store.set_all(values).map(|_| ())
    }

    fn poll_control(&mut self, handle: &mut dyn FnMut(ControlRequest) -> Reply) {
        while let Some(request) = self.control_requests.pop_front() {
            let reply = handle(request);
            self.control_replies.push((request, reply));
        }
    }

    fn rosout(&mut self, level: Level, text: &str) {
        self.rosout_lines.push((level, text.to_string()));
    }

    fn wait(&mut self, until: Instant) {
        // Nothing arrives in memory while the test sleeps.
        std::thread::sleep(until.saturating_duration_since(Instant::now()));
    }
}

/// The node's publications, kept.
#[derive(Default)]
pub struct FakeOutlet {
    /// Clouds published, oldest first.
    pub points: Vec<PointCloud2>,
    /// Marker arrays published.
    pub markers: Vec<MarkerArray>,
    /// Diagnostics published.
    pub diagnostics: Vec<DiagnosticArray>,
    /// `/tf` messages published.
    pub tf: Vec<TFMessage>,
    /// While true, clouds and markers are dropped as on a full window (and counted).
    pub window_full: bool,
    counts: OutletCounts,
}

impl Outlet for FakeOutlet {
    fn publish_points(&mut self, cloud: PointCloud2) -> PublishOutcome {
        if self.window_full {
            self.counts.points_dropped += 1;
            return PublishOutcome::DroppedWindowFull;
        }
        self.points.push(cloud);
        PublishOutcome::Sent
    }

    fn publish_markers(&mut self, markers: MarkerArray) -> PublishOutcome {
        if self.window_full {
            self.counts.markers_dropped += 1;
            return PublishOutcome::DroppedWindowFull;
        }
        self.markers.push(markers);
        PublishOutcome::Sent
    }

    fn publish_diagnostics(&mut self, diagnostics: DiagnosticArray) {
        self.diagnostics.push(diagnostics);
    }

    fn publish_tf(&mut self, tf: TFMessage) {
        self.tf.push(tf);
    }

    fn counts(&self) -> OutletCounts {
        self.counts
    }
}
