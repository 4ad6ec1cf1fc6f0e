//! DDS plumbing that `ros2-client` leaves to the application.
//!
//! - [`context`]: a `Context` that honours `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE` and
//!   `ROS_LOCALHOST_ONLY`, as every rmw does.
//! - [`names`]: resolves relative and `~/` names to absolute ones (ros2-client mangles a
//!   relative name in the root namespace).
//! - [`parameters`]: declared, typed, range-checked parameters served over the six
//!   `rcl_interfaces` services with full descriptors, and `/parameter_events`.
//! - [`qos`]: QoS presets (sensor data, `/tf`, `/tf_static`, services) and a publisher that never
//!   blocks the simulation.
//! - [`services`]: `~/reset` (`std_srvs/srv/Trigger`) and `~/pause` (`std_srvs/srv/SetBool`).
//!
//! Everything here is polled from the node's loop: no call blocks, so the loop keeps its rate.
//! Between turns the loop sleeps on a `mio` poll with which the services are registered
//! (`ParameterServer::register`, `ControlServices::register`) and its readers, so a request
//! ends the sleep; a poll that stopped at its bound says so (`saturated`).
//!
//! ```no_run
//! use cloth_sim::ros::dds::{context, names, parameters, qos, services};
//! use parameters::{ParameterServer, ParameterSpec, ParameterStore, ParameterValue};
//! use ros2_client::{MessageTypeName, NodeName};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let (ctx, _settings) = context::context_from_env()?;
//! let (ns, name) = ("/", "cloth_sim");
//! let mut node = ctx.new_node(NodeName::new(ns, name)?, parameters::node_options())?;
//!
//! let specs = vec![ParameterSpec::new("sim.rate_hz", 60.0, "Frames per second [Hz]")
//!     .float_range(1.0, 240.0, 0.0)];
//! let mut store = ParameterStore::new(specs)?.with_validator(|_values, _changed| Ok(()));
//! let overrides = vec![("sim.rate_hz".to_string(), ParameterValue::Double(30.0))];
//! let unknown = store.apply_overrides(overrides)?; // warn about these
//! let mut params = ParameterServer::new(&mut node, store)?;
//! let mut control = services::ControlServices::new(&mut node)?;
//!
//! let topic_name = names::absolute(&names::resolve(ns, name, "cloth/points")?)?;
//! let points_type = MessageTypeName::new("sensor_msgs", "PointCloud2");
//! let topic = qos::windowed_topic(&ctx, &topic_name, &points_type, &qos::reliable(5), 4)?;
//! let points = qos::NonBlockingPublisher::<Vec<u8>>::create(&mut node, &topic, qos::reliable(5))?;
//!
//! // The spinner serves discovery and rosout; run it on any executor, keep `node` alive.
//! let spinner = node.spinner()?;
//! std::thread::spawn(move || futures::executor::block_on(spinner.spin()));
//!
//! loop {
//!     for changed in params.poll() {
//!         let _rate = params.values().f64("sim.rate_hz"); // apply `changed`
//!     }
//!     control.poll(|request| match request {
//!         services::ControlRequest::Reset => services::Reply::ok("reset"),
//!         services::ControlRequest::Pause(p) => services::Reply::ok(format!("paused={p}")),
//!     });
//!     let _ = points.publish(Vec::new()); // a dropped frame is counted in points.dropped()
//! #   break;
//! }
//! # Ok(())
//! # }
//! ```

pub mod context;
pub mod names;
pub mod parameters;
pub mod qos;
pub mod services;
