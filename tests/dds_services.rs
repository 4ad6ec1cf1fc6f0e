//! The node's services over real DDS: a `ros2-client` client in its own participant lists,
//! gets, describes and sets parameters on a [`ParameterServer`], sees a rejection reason and
//! the value unchanged, receives `/parameter_events`, and calls `~/reset` and `~/pause`.
//!
//! Loopback only, a leased private domain per test (`support::domain`), every wait under a
//! timeout.

mod support;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::thread;
use std::time::{Duration, Instant};

use cloth_sim::ros::dds::context::{DdsSettings, DiscoveryRange};
use cloth_sim::ros::dds::parameters::{
    node_options, ParameterServer, ParameterSpec, ParameterStore, ParameterValue,
};
use cloth_sim::ros::dds::qos;
use cloth_sim::ros::dds::services::{
    ControlRequest, ControlServices, Reply, SetBoolRequest, SetBoolResponse, TriggerRequest,
    TriggerResponse,
};
use futures::StreamExt;
use ros2_client::{
    parameters::raw,
    rcl_interfaces::{
        DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
        GetParameterTypesResponse, GetParametersRequest, GetParametersResponse,
        ListParametersRequest, ListParametersResponse, SetParametersAtomicallyResponse,
        SetParametersRequest, SetParametersResponse,
    },
    Client, Context, Message, MessageTypeName, Name, Node, NodeName, NodeOptions, ServiceMapping,
    ServiceTypeName,
};

/// The nodes' namespace, unique to this run.
fn namespace() -> String {
    format!("/dds_test_p{}", std::process::id())
}
/// Longest any one test may take.
const TEST_TIMEOUT: Duration = Duration::from_secs(60);
/// One service call attempt; discovery may lose the first request, so calls are retried.
/// (`Client::wait_for_service` is not used: in 3 of 10 runs it never resolved in 20 s.)
const CALL_TIMEOUT: Duration = Duration::from_secs(2);
const CALL_ATTEMPTS: usize = 8;

fn context(domain: u16) -> Context {
    DdsSettings {
        domain_id: domain,
        discovery_range: DiscoveryRange::Localhost,
        ignored_static_peers: None,
    }
    .create_context()
    .expect("DDS context on loopback")
}

fn specs() -> Vec<ParameterSpec> {
    vec![
        ParameterSpec::new("sim.rate_hz", 60.0, "Frames published per second [Hz]")
            .float_range(1.0, 240.0, 0.0),
        ParameterSpec::new("garment.rows", 32_i64, "Rows of the skirt mesh")
            .integer_range(4, 128, 4),
        ParameterSpec::new("integrator", "fb_euler", "Time integrator")
            .choices(&["fb_euler", "euler", "rk4"]),
        ParameterSpec::new("skeleton.fixed_frame", "world", "Fixed frame").read_only(),
    ]
}

/// What the server's loop saw, sent to the test.
#[derive(Debug, PartialEq)]
enum Seen {
    Changed(Vec<String>),
    Control(ControlRequest),
}

/// The node side: a thread polling the parameter and control services every 5 ms, as the
/// node loop will, until `stop` (or the test timeout).
struct ServerNode {
    stop: Arc<AtomicBool>,
    seen: mpsc::Receiver<Seen>,
    thread: Option<thread::JoinHandle<()>>,
}

impl ServerNode {
    fn start(rt: &tokio::runtime::Runtime, domain: u16, name: &str) -> ServerNode {
        let ctx = context(domain);
        let mut node = ctx
            .new_node(NodeName::new(&namespace(), name).unwrap(), node_options())
            .unwrap();
        let store = ParameterStore::new(specs()).unwrap();
        let mut params = ParameterServer::new(&mut node, store).unwrap();
        let mut control = ControlServices::new(&mut node).unwrap();
        rt.spawn(node.spinner().unwrap().spin());

        let stop = Arc::new(AtomicBool::new(false));
        let (tx, seen) = mpsc::channel();
        let stop_flag = Arc::clone(&stop);
        let thread = thread::spawn(move || {
            let _keep_alive = (ctx, node);
            let start = Instant::now();
            let mut paused = false;
            while !stop_flag.load(Ordering::Relaxed) && start.elapsed() < TEST_TIMEOUT {
                let changed = params.poll();
                if !changed.is_empty() {
                    let _ = tx.send(Seen::Changed(changed));
                }
                control.poll(|request| {
                    let _ = tx.send(Seen::Control(request));
                    match request {
                        ControlRequest::Reset => Reply::ok("cloth reset onto the body"),
                        ControlRequest::Pause(p) if p == paused => Reply::failed(format!(
                            "already {}",
                            if p { "paused" } else { "running" }
                        )),
                        ControlRequest::Pause(p) => {
                            paused = p;
                            Reply::ok(if p { "paused" } else { "resumed" })
                        }
                    }
                });
                thread::sleep(Duration::from_millis(5));
            }
        });
        ServerNode {
            stop,
            seen,
            thread: Some(thread),
        }
    }

    fn next_seen(&self) -> Seen {
        self.seen
            .recv_timeout(Duration::from_secs(5))
            .expect("the server loop reported nothing")
    }
}

impl Drop for ServerNode {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The peer side: a node in another participant, as `ros2 param` or rclpy would be.
struct Peer {
    _ctx: Context,
    node: Node,
    target: String,
}

impl Peer {
    fn start(rt: &tokio::runtime::Runtime, domain: u16, name: &str, target: &str) -> Peer {
        let ctx = context(domain);
        let mut node = ctx
            .new_node(
                NodeName::new(&namespace(), name).unwrap(),
                NodeOptions::new().start_parameter_services(false),
            )
            .unwrap();
        rt.spawn(node.spinner().unwrap().spin());
        Peer {
            _ctx: ctx,
            node,
            target: format!("{}/{target}", namespace()),
        }
    }

    fn client<Req, Resp>(&mut self, service: &str, pkg: &str, ty: &str) -> Client<Req, Resp>
    where
        Req: Message + Clone + 'static,
        Resp: Message + 'static,
    {
        self.node
            .create_client(
                ServiceMapping::Enhanced,
                &Name::new(&self.target, service).unwrap(),
                &ServiceTypeName::new(pkg, ty),
                qos::services(),
                qos::services(),
            )
            .unwrap()
    }
}

/// Calls `client`, retrying while discovery settles.
async fn call<Req, Resp>(client: &Client<Req, Resp>, request: Req) -> Resp
where
    Req: Message + Clone + 'static,
    Resp: Message + 'static,
{
    for _ in 0..CALL_ATTEMPTS {
        if let Ok(Ok(response)) =
            tokio::time::timeout(CALL_TIMEOUT, client.async_call_service(request.clone())).await
        {
            return response;
        }
    }
    panic!("no response after {CALL_ATTEMPTS} attempts");
}

fn param(name: &str, value: ParameterValue) -> raw::Parameter {
    raw::Parameter {
        name: name.to_string(),
        value: ParameterValue::to_wire(Some(&value)),
    }
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}

#[test]
fn parameters_are_listed_described_and_set_over_services() {
    let rt = runtime();
    let domain = support::domain();
    let server = ServerNode::start(&rt, domain.id, "cloth_params");
    let mut peer = Peer::start(&rt, domain.id, "param_peer", "cloth_params");

    let list: Client<ListParametersRequest, ListParametersResponse> =
        peer.client("list_parameters", "rcl_interfaces", "ListParameters");
    let get: Client<GetParametersRequest, GetParametersResponse> =
        peer.client("get_parameters", "rcl_interfaces", "GetParameters");
    let get_types: Client<GetParameterTypesRequest, GetParameterTypesResponse> =
        peer.client("get_parameter_types", "rcl_interfaces", "GetParameterTypes");
    let describe: Client<DescribeParametersRequest, DescribeParametersResponse> = peer.client(
        "describe_parameters",
        "rcl_interfaces",
        "DescribeParameters",
    );
    let set: Client<SetParametersRequest, SetParametersResponse> =
        peer.client("set_parameters", "rcl_interfaces", "SetParameters");
    let set_atomically: Client<SetParametersRequest, SetParametersAtomicallyResponse> = peer
        .client(
            "set_parameters_atomically",
            "rcl_interfaces",
            "SetParametersAtomically",
        );
    let events_topic = peer
        .node
        .create_topic(
            &Name::new("/", "parameter_events").unwrap(),
            MessageTypeName::new("rcl_interfaces", "ParameterEvent"),
            &qos::parameter_events(),
        )
        .unwrap();
    let events = peer
        .node
        .create_subscription::<raw::ParameterEvent>(&events_topic, Some(qos::reliable(100)))
        .unwrap();

    let get_value = |name: &'static str| {
        let get = &get;
        async move {
            let response = call(
                get,
                GetParametersRequest {
                    names: vec![name.to_string()],
                },
            )
            .await;
            assert_eq!(response.values.len(), 1);
            ParameterValue::from_wire(response.values[0].clone()).unwrap()
        }
    };

    rt.block_on(async {
        tokio::time::timeout(TEST_TIMEOUT, async {
            // list
            let listed = call(
                &list,
                ListParametersRequest {
                    prefixes: vec![],
                    depth: 0,
                },
            )
            .await;
            assert_eq!(
                listed.result.names,
                [
                    "garment.rows",
                    "integrator",
                    "sim.rate_hz",
                    "skeleton.fixed_frame"
                ]
            );
            assert_eq!(listed.result.prefixes, ["garment", "sim", "skeleton"]);

            // get, including an undeclared name
            assert_eq!(
                get_value("sim.rate_hz").await,
                Some(ParameterValue::Double(60.0))
            );
            assert_eq!(get_value("no.such").await, None);
            let types = call(
                &get_types,
                GetParameterTypesRequest {
                    names: vec!["garment.rows".into(), "integrator".into(), "no.such".into()],
                },
            )
            .await;
            assert_eq!(types.values, [2, 4, 0]);

            // describe: descriptions, ranges (rqt_reconfigure's sliders), read-only
            let described = call(
                &describe,
                DescribeParametersRequest {
                    names: vec![
                        "sim.rate_hz".into(),
                        "garment.rows".into(),
                        "skeleton.fixed_frame".into(),
                    ],
                },
            )
            .await;
            let [rate, rows, frame] = &described.values[..] else {
                panic!("expected 3 descriptors, got {:?}", described.values);
            };
            assert_eq!(rate.name, "sim.rate_hz");
            assert_eq!(rate.r#type, 3);
            assert_eq!(rate.description, "Frames published per second [Hz]");
            assert_eq!(rate.floating_point_range.len(), 1);
            assert_eq!(rate.floating_point_range[0].from_value, 1.0);
            assert_eq!(rate.floating_point_range[0].to_value, 240.0);
            assert!(rate.integer_range.is_empty());
            assert_eq!(rows.integer_range[0].step, 4);
            assert!(frame.read_only);

            // an out-of-range set is refused with the range, and changes nothing
            let refused = call(
                &set,
                SetParametersRequest {
                    parameter: vec![param("sim.rate_hz", ParameterValue::Double(1000.0))],
                },
            )
            .await;
            assert!(!refused.results[0].successful);
            let reason = &refused.results[0].reason;
            assert!(
                reason.contains("sim.rate_hz") && reason.contains("[1, 240]"),
                "{reason}"
            );
            assert_eq!(
                get_value("sim.rate_hz").await,
                Some(ParameterValue::Double(60.0))
            );

            // read-only and wrong type are refused too
            let refused = call(
                &set,
                SetParametersRequest {
                    parameter: vec![
                        param("skeleton.fixed_frame", ParameterValue::String("map".into())),
                        param("integrator", ParameterValue::Double(1.0)),
                    ],
                },
            )
            .await;
            assert!(refused.results.iter().all(|r| !r.successful), "{refused:?}");

            // an accepted set changes the value, reaches the node loop, and is published
            let mut event_stream = Box::pin(events.async_stream());
            let accepted = call(
                &set,
                SetParametersRequest {
                    parameter: vec![param("sim.rate_hz", ParameterValue::Double(30.0))],
                },
            )
            .await;
            assert!(accepted.results[0].successful, "{accepted:?}");
            assert_eq!(
                get_value("sim.rate_hz").await,
                Some(ParameterValue::Double(30.0))
            );
            assert_eq!(
                server.next_seen(),
                Seen::Changed(vec!["sim.rate_hz".into()])
            );
            let event = loop {
                let (event, _) = tokio::time::timeout(Duration::from_secs(5), event_stream.next())
                    .await
                    .expect("no /parameter_events message")
                    .unwrap()
                    .unwrap();
                if event.node == format!("{}/cloth_params", namespace())
                    && !event.changed_parameters.is_empty()
                {
                    break event;
                }
            };
            assert_eq!(event.changed_parameters.len(), 1);
            assert_eq!(event.changed_parameters[0].name, "sim.rate_hz");
            assert_eq!(
                ParameterValue::from_wire(event.changed_parameters[0].value.clone()),
                Ok(Some(ParameterValue::Double(30.0)))
            );

            // atomically: one bad value refuses the whole request
            let refused = call(
                &set_atomically,
                SetParametersRequest {
                    parameter: vec![
                        param("integrator", ParameterValue::String("rk4".into())),
                        param("garment.rows", ParameterValue::Integer(30)),
                    ],
                },
            )
            .await;
            assert!(!refused.result.successful);
            assert!(
                refused.result.reason.contains("garment.rows"),
                "{refused:?}"
            );
            assert_eq!(
                get_value("integrator").await,
                Some(ParameterValue::String("fb_euler".into()))
            );
            let accepted = call(
                &set_atomically,
                SetParametersRequest {
                    parameter: vec![
                        param("integrator", ParameterValue::String("rk4".into())),
                        param("garment.rows", ParameterValue::Integer(48)),
                    ],
                },
            )
            .await;
            assert!(accepted.result.successful, "{accepted:?}");
            assert_eq!(
                get_value("garment.rows").await,
                Some(ParameterValue::Integer(48))
            );
            assert_eq!(
                server.next_seen(),
                Seen::Changed(vec!["integrator".into(), "garment.rows".into()])
            );
        })
        .await
        .expect("test timed out");
    });
}

#[test]
fn reset_and_pause_reach_the_node_loop() {
    let rt = runtime();
    let domain = support::domain();
    let server = ServerNode::start(&rt, domain.id, "cloth_control");
    let mut peer = Peer::start(&rt, domain.id, "control_peer", "cloth_control");
    let reset: Client<TriggerRequest, TriggerResponse> =
        peer.client("reset", "std_srvs", "Trigger");
    let pause: Client<SetBoolRequest, SetBoolResponse> =
        peer.client("pause", "std_srvs", "SetBool");

    rt.block_on(async {
        tokio::time::timeout(TEST_TIMEOUT, async {
            let reply = call(&reset, TriggerRequest::default()).await;
            assert!(reply.success);
            assert_eq!(reply.message, "cloth reset onto the body");

            // A first call may be retried (request delivered, response lost while discovery
            // settles), so warm up with one that changes nothing.
            let reply = call(&pause, SetBoolRequest { data: false }).await;
            assert_eq!(
                (reply.success, reply.message.as_str()),
                (false, "already running")
            );
            let reply = call(&pause, SetBoolRequest { data: true }).await;
            assert_eq!((reply.success, reply.message.as_str()), (true, "paused"));
            let reply = call(&pause, SetBoolRequest { data: true }).await;
            assert_eq!(
                (reply.success, reply.message.as_str()),
                (false, "already paused")
            );
            let reply = call(&pause, SetBoolRequest { data: false }).await;
            assert_eq!((reply.success, reply.message.as_str()), (true, "resumed"));
        })
        .await
        .expect("test timed out");
    });

    // Retried calls may deliver a request twice, so check order, not count.
    let mut seen = Vec::new();
    while let Ok(s) = server.seen.recv_timeout(Duration::from_millis(200)) {
        if seen.last() != Some(&s) {
            seen.push(s);
        }
    }
    assert_eq!(
        seen,
        [
            Seen::Control(ControlRequest::Reset),
            Seen::Control(ControlRequest::Pause(false)),
            Seen::Control(ControlRequest::Pause(true)),
            Seen::Control(ControlRequest::Pause(false)),
        ]
    );
}
