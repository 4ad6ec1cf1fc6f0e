//! The node's [`Transport`] and [`Outlet`] on RustDDS (through ros2-client).

use std::time::Instant;

use log::Level;
use ros2_client::{NodeName, QosProfile, Subscription};
use rustdds::mio1;

use super::transport::{InputNeeds, Outlet, OutletCounts, Taken, Transport};
use super::NodeError;
use crate::ros::args::NameResolver;
use crate::ros::dds::context::{self, DdsSettings};
use crate::ros::dds::names;
use crate::ros::dds::parameters::{
    self as dds_params, ParameterServer, ParameterStore, ParameterValue, ParameterValues,
};
use crate::ros::dds::qos::{self, NonBlockingPublisher, PublishOutcome};
use crate::ros::dds::services::{ControlRequest, ControlServices, Reply};
use crate::ros::msgs::cloth_sim::Skeleton;
use crate::ros::msgs::diagnostic_msgs::DiagnosticArray;
use crate::ros::msgs::rosgraph_msgs::Clock;
use crate::ros::msgs::sensor_msgs::PointCloud2;
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::ros::msgs::visualization_msgs::MarkerArray;
use crate::ros::msgs::RosMessage;

/// Frames a reliable subscriber may leave unacknowledged before frames are dropped. A reader
/// acknowledges when RustDDS's writer sends a heartbeat, which it does every 100 ms while data
/// is unacknowledged and every 1 s once all is: the window must hold a second of frames, or a
/// healthy subscriber sees the rate collapse to a few frames per heartbeat (seen: 10 Hz with 4).
const WINDOW: usize = 64;

/// The participant, the node, its services and its readers.
pub struct DdsTransport {
    // Declared before `context` so the node goes first.
    node: ros2_client::Node,
    resolver: NameResolver,
    server: ParameterServer,
    control: ControlServices,
    // Only while the skeleton comes from TF or the topic: a `/tf` reader in the same participant
    // as the demo's `/tf` writer never acknowledges it under RustDDS (no locators for a local
    // reader), which filled the writer's window and stopped the demo's `/tf` after a few messages.
    tf: Option<Subscription<TFMessage>>,
    tf_static: Option<Subscription<TFMessage>>,
    skeleton: Option<Subscription<Skeleton>>,
    clock: Option<Subscription<Clock>>,
    /// Every reader and service registered, so that [`Transport::wait`] returns when one has
    /// something (a reader dropped leaves it with its socket).
    poll: mio1::Poll,
    events: mio1::Events,
    /// Per reader (`/tf`, `/tf_static`, Skeleton, `/clock`): its last take gave a message, so
    /// it may hold more whose wake-up that take consumed; the next wait must not sleep.
    undrained: [bool; 4],
    /// The poll failed once (said once; the waits sleep instead).
    poll_failed: bool,
    _context: ros2_client::Context,
}

/// The node's publishers.
pub struct DdsOutlet {
    points: NonBlockingPublisher<PointCloud2>,
    markers: NonBlockingPublisher<MarkerArray>,
    diagnostics: NonBlockingPublisher<DiagnosticArray>,
    tf: NonBlockingPublisher<TFMessage>,
}

/// Joins the domain of the environment (`ROS_DOMAIN_ID`, ...) as the node `resolver` names:
/// the parameter services over `store`, `~/reset`, `~/pause`, the readers `needs` asks for
/// and the node's publishers.
pub fn connect(
    resolver: &NameResolver,
    store: ParameterStore,
    needs: &InputNeeds,
) -> Result<(DdsTransport, DdsOutlet, DdsSettings), NodeError> {
    let (ctx, settings) = context::context_from_env()?;
    if let Some(peers) = &settings.ignored_static_peers {
        log::warn!("ROS_STATIC_PEERS={peers:?} is not supported by RustDDS; ignored");
    }
    let fqn = resolver.fully_qualified_node_name();
    let name = NodeName::new(resolver.namespace(), resolver.node_name())
        .map_err(|e| NodeError::Config(format!("node name {fqn}: {e:?}")))?;
    let mut node = ctx
        .new_node(name, dds_params::node_options())
        .map_err(|e| NodeError::setup("cannot create the node", e))?;
    let mut server = ParameterServer::with_names(&mut node, store, resolver)?;
    let mut control = ControlServices::with_names(&mut node, resolver)?;
    let poll = mio1::Poll::new().map_err(|e| NodeError::setup("cannot make the node's poll", e))?;
    let registered = server
        .register(poll.registry())
        .and_then(|()| control.register(poll.registry()));
    registered.map_err(|e| NodeError::setup("cannot register the node's services", e))?;
    let mut transport = DdsTransport {
        node,
        resolver: resolver.clone(),
        server,
        control,
        tf: None,
        tf_static: None,
        skeleton: None,
        clock: None,
        poll,
        events: mio1::Events::with_capacity(64),
        undrained: [false; 4],
        poll_failed: false,
        _context: ctx.clone(),
    };
    transport.subscribe(needs)?;
    let (node, r) = (&mut transport.node, resolver);
    let tf = advertise(&ctx, node, r, "/tf", qos::tf(), 16)?;
    let outlet = DdsOutlet {
        points: advertise(&ctx, node, r, "cloth/points", qos::reliable(5), WINDOW)?,
        markers: advertise(&ctx, node, r, "cloth/markers", qos::reliable(5), WINDOW)?,
        diagnostics: advertise(&ctx, node, r, "/diagnostics", qos::reliable(10), 16)?,
        tf,
    };
    Ok((transport, outlet, settings))
}

/// Subscribes `name` and registers the reader with `registry`.
fn subscribe<M: RosMessage + 'static>(
    node: &mut ros2_client::Node,
    registry: &mio1::Registry,
    resolver: &NameResolver,
    name: &str,
    qos: QosProfile,
) -> Result<Subscription<M>, NodeError> {
    let resolved = resolver
        .resolve_topic(name)
        .map_err(|e| NodeError::setup(&format!("topic {name}"), e))?;
    let topic_name = names::absolute(&resolved)?;
    let topic = node
        .create_topic(&topic_name, M::message_type_name(), &qos)
        .map_err(|e| NodeError::setup(&format!("cannot create topic {resolved}"), e))?;
    let mut sub = node
        .create_subscription::<M>(&topic, Some(qos))
        .map_err(|e| NodeError::setup(&format!("cannot subscribe to {resolved}"), e))?;
    let interest = mio1::Interest::READABLE;
    mio1::event::Source::register(&mut sub, registry, mio1::Token(0), interest)
        .map_err(|e| NodeError::setup(&format!("cannot register the reader of {resolved}"), e))?;
    Ok(sub)
}

fn advertise<M: RosMessage>(
    ctx: &ros2_client::Context,
    node: &mut ros2_client::Node,
    resolver: &NameResolver,
    name: &str,
    qos: QosProfile,
    window: usize,
) -> Result<NonBlockingPublisher<M>, NodeError> {
    let resolved = resolver
        .resolve_topic(name)
        .map_err(|e| NodeError::setup(&format!("topic {name}"), e))?;
    let topic_name = names::absolute(&resolved)?;
    let topic = qos::windowed_topic(ctx, &topic_name, &M::message_type_name(), &qos, window)
        .map_err(|e| NodeError::setup(&format!("cannot create topic {resolved}"), e))?;
    NonBlockingPublisher::create(node, &topic, qos)
        .map_err(|e| NodeError::setup(&format!("cannot advertise {resolved}"), e))
}

/// Takes one message, the decoding error as text; `undrained` says whether one was there.
fn take<M: RosMessage + 'static>(sub: &Option<Subscription<M>>, undrained: &mut bool) -> Taken<M> {
    let taken = take_one(sub);
    *undrained = taken.is_some();
    taken
}

fn take_one<M: RosMessage + 'static>(sub: &Option<Subscription<M>>) -> Taken<M> {
    match sub.as_ref()?.take() {
        Ok(Some((m, _))) => Some(Ok(m)),
        Ok(None) => None,
        Err(e) => Some(Err(format!("{e:?}"))),
    }
}

impl Transport for DdsTransport {
    fn subscribe(&mut self, needs: &InputNeeds) -> Result<(), NodeError> {
        let (node, r) = (&mut self.node, &self.resolver);
        let registry = self.poll.registry();
        if needs.tf && self.tf.is_none() {
            self.tf = Some(subscribe(node, registry, r, "/tf", qos::tf())?);
            let tf_static = subscribe(node, registry, r, "/tf_static", qos::tf_static())?;
            self.tf_static = Some(tf_static);
        }
        match &needs.skeleton {
            Some(topic) if self.skeleton.is_none() => {
                let depth = ros2_client::qos::History::KeepLast { depth: 20 };
                let qos = qos::sensor_data().history(depth);
                self.skeleton = Some(subscribe(node, registry, r, topic, qos)?);
            }
            Some(_) => {}
            None => self.skeleton = None,
        }
        if needs.clock && self.clock.is_none() {
            self.clock = Some(subscribe(node, registry, r, "/clock", qos::sensor_data())?);
        } else if !needs.clock {
            self.clock = None;
        }
        Ok(())
    }

    fn take_tf(&mut self, is_static: bool) -> Taken<TFMessage> {
        match is_static {
            true => take(&self.tf_static, &mut self.undrained[1]),
            false => take(&self.tf, &mut self.undrained[0]),
        }
    }

    fn take_skeleton(&mut self) -> Taken<Skeleton> {
        take(&self.skeleton, &mut self.undrained[2])
    }

    fn take_clock(&mut self) -> Taken<Clock> {
        take(&self.clock, &mut self.undrained[3])
    }

    fn poll_parameters(&mut self) -> Vec<String> {
        self.server.poll()
    }

    fn parameters(&self) -> &ParameterValues {
        self.server.values()
    }

    fn set_parameters(&mut self, values: Vec<(String, ParameterValue)>) -> Result<(), String> {
        self.server.set(values)
    }

    fn poll_control(&mut self, handle: &mut dyn FnMut(ControlRequest) -> Reply) {
        self.control.poll(handle);
    }

    fn wait(&mut self, until: Instant) {
        // A take consumes its reader's wake-up: one stopped at the node's bound (or a service
        // at its own) may hold more, and nothing would end the wait for them.
        let more = self.undrained.iter().any(|&u| u);
        if more || self.server.saturated() || self.control.saturated() {
            return;
        }
        let timeout = until.saturating_duration_since(Instant::now());
        if timeout.is_zero() {
            return;
        }
        if self.poll_failed {
            std::thread::sleep(timeout);
            return;
        }
        // The events need no reading: every turn takes from every reader and service, which
        // also drains their wake-ups.
        match self.poll.poll(&mut self.events, Some(timeout)) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => {
                log::warn!("cannot wait for DDS input ({e}); sleeping between turns instead");
                self.poll_failed = true;
                std::thread::sleep(timeout);
            }
        }
    }

    fn rosout(&mut self, level: Level, text: &str) {
        use ros2_client::rosout::RosoutRaw;
        let level = match level {
            Level::Error => ros2_client::log::LogLevel::Error,
            Level::Warn => ros2_client::log::LogLevel::Warn,
            Level::Info => ros2_client::log::LogLevel::Info,
            _ => ros2_client::log::LogLevel::Debug,
        };
        self.node.rosout_raw(
            ros2_client::builtin_interfaces::Time::now(),
            level,
            self.node.base_name(),
            text,
            file!(),
            "run",
            line!(),
        );
    }
}

impl Outlet for DdsOutlet {
    fn publish_points(&mut self, cloud: PointCloud2) -> PublishOutcome {
        self.points.publish(cloud)
    }

    fn publish_markers(&mut self, markers: MarkerArray) -> PublishOutcome {
        self.markers.publish(markers)
    }

    fn publish_diagnostics(&mut self, diagnostics: DiagnosticArray) {
        let _ = self.diagnostics.publish(diagnostics);
    }

    fn publish_tf(&mut self, tf: TFMessage) {
        let _ = self.tf.publish(tf);
    }

    fn counts(&self) -> OutletCounts {
        OutletCounts {
            points_dropped: self.points.dropped(),
            markers_dropped: self.markers.dropped(),
            failed: self.points.failed() + self.markers.failed(),
        }
    }
}
