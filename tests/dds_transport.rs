//! The node's DDS transport over real DDS (`app::node::dds`): a reader or a service the node
//! stopped at its per-turn bound ends the next wait at once. Taking a message or a request
//! drains its wake-up, so what is left behind would otherwise wait for the next timeout.
//!
//! A leased private domain (`support::domain`), loopback only, every wait under a timeout.

mod support;

use std::sync::Mutex;
use std::time::{Duration, Instant};

use cloth_sim::app::node::dds::{connect, DdsTransport};
use cloth_sim::app::node::inputs::MAX_TAKE;
use cloth_sim::app::node::transport::{InputNeeds, Transport};
use cloth_sim::ros::args::{NameResolver, RosArgs};
use cloth_sim::ros::dds::context::{DdsSettings, DiscoveryRange};
use cloth_sim::ros::dds::parameters::{ParameterSpec, ParameterStore};
use cloth_sim::ros::dds::qos::{self, NonBlockingPublisher, PublishOutcome};
use cloth_sim::ros::dds::services::MAX_REQUESTS_PER_POLL;
use cloth_sim::ros::msgs::builtin_interfaces::Time;
use cloth_sim::ros::msgs::geometry_msgs::{Quaternion, Transform, TransformStamped, Vector3};
use cloth_sim::ros::msgs::std_msgs::Header;
use cloth_sim::ros::msgs::tf2_msgs::TFMessage;
use ros2_client::rcl_interfaces::{ListParametersRequest, ListParametersResponse};
use ros2_client::{
    Client, MessageTypeName, Name, Node, NodeName, NodeOptions, ServiceMapping, ServiceTypeName,
};

const DISCOVERY_TIMEOUT: Duration = Duration::from_secs(20);
/// Messages sent in one burst: more than a turn takes.
const BURST: usize = MAX_TAKE + 36;

fn transform(k: usize) -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: Header {
                stamp: Time::from_secs_f64(1000.0 + k as f64 * 0.01),
                frame_id: "world".into(),
            },
            child_frame_id: "pelvis".into(),
            transform: Transform {
                translation: Vector3 {
                    x: k as f64 * 1e-3,
                    y: 0.0,
                    z: 1.0,
                },
                rotation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                },
            },
        }],
    }
}

/// The node's transport, subscribed to `/tf`, in namespace `ns` of `domain`.
fn transport(domain: &support::Domain, ns: &str) -> DdsTransport {
    // `connect` joins the domain the environment names, as the node does; the tests of this
    // binary run on threads, so one at a time sets it and connects.
    static ENV: Mutex<()> = Mutex::new(());
    let _env = ENV.lock().unwrap_or_else(|e| e.into_inner());
    std::env::set_var("ROS_DOMAIN_ID", domain.id.to_string());
    std::env::set_var("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST");
    let resolver = NameResolver::new("cloth_sim", ns, &RosArgs::default()).unwrap();
    let spec = ParameterSpec::new("sim.rate_hz", 60.0, "rate [Hz]");
    let store = ParameterStore::new([spec]).unwrap();
    let needs = InputNeeds {
        tf: true,
        skeleton: None,
        clock: false,
    };
    connect(&resolver, store, &needs).expect("the transport").0
}

/// A peer node in its own participant.
fn peer(domain: &support::Domain, ns: &str, name: &str) -> (ros2_client::Context, Node) {
    let ctx = DdsSettings {
        domain_id: domain.id,
        discovery_range: DiscoveryRange::Localhost,
        ignored_static_peers: None,
    }
    .create_context()
    .expect("DDS context on loopback");
    let node = ctx
        .new_node(NodeName::new(ns, name).unwrap(), NodeOptions::new())
        .unwrap();
    (ctx, node)
}

/// This process's namespace for `test`.
fn namespace(test: &str) -> String {
    format!("/dds_transport_{test}_p{}", std::process::id())
}

#[test]
fn a_reader_left_at_the_turns_bound_does_not_let_the_next_wait_sleep() {
    let domain = support::domain();
    let ns = namespace("tf");
    let mut transport = transport(&domain, &ns);
    let (_ctx, mut node) = peer(&domain, &ns, "tf_peer");
    let topic = node
        .create_topic(
            &Name::new("/", "tf").unwrap(),
            MessageTypeName::new("tf2_msgs", "TFMessage"),
            &qos::tf(),
        )
        .unwrap();
    let tf = NonBlockingPublisher::<TFMessage>::create(&mut node, &topic, qos::tf()).unwrap();

    // Discovery: publish until the transport's reader has one, then drain it.
    let start = Instant::now();
    loop {
        assert!(
            start.elapsed() < DISCOVERY_TIMEOUT,
            "the reader never received /tf"
        );
        assert_eq!(tf.publish(transform(0)), PublishOutcome::Sent);
        std::thread::sleep(Duration::from_millis(50));
        if transport.take_tf(false).is_some() {
            break;
        }
    }
    while transport.take_tf(false).is_some() {}

    // A burst larger than a turn, all delivered before the turn begins.
    for k in 1..=BURST {
        assert_eq!(
            tf.publish(transform(k)),
            PublishOutcome::Sent,
            "message {k}"
        );
        if k % 8 == 0 {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    std::thread::sleep(Duration::from_secs(1));
    for k in 0..MAX_TAKE {
        let m = transport.take_tf(false);
        assert!(matches!(m, Some(Ok(_))), "take {k} of the turn: {m:?}");
    }

    // The turn stopped at its bound with messages left: the wait must not sleep on them.
    let t0 = Instant::now();
    transport.wait(t0 + Duration::from_secs(30));
    let waited = t0.elapsed();
    assert!(
        waited < Duration::from_secs(10),
        "the wait slept {waited:?} with messages left in the reader"
    );
    let mut left = 0;
    while let Some(m) = transport.take_tf(false) {
        assert!(m.is_ok(), "{m:?}");
        left += 1;
    }
    assert!(
        left > 0,
        "the burst left messages after the turn's {MAX_TAKE}"
    );
}

#[test]
fn a_service_left_at_its_bound_does_not_let_the_next_wait_sleep() {
    let domain = support::domain();
    let ns = namespace("params");
    let mut transport = transport(&domain, &ns);
    let (_ctx, mut node) = peer(&domain, &ns, "param_peer");
    let list: Client<ListParametersRequest, ListParametersResponse> = node
        .create_client(
            ServiceMapping::Enhanced,
            &Name::new(&format!("{ns}/cloth_sim"), "list_parameters").unwrap(),
            &ServiceTypeName::new("rcl_interfaces", "ListParameters"),
            qos::services(),
            qos::services(),
        )
        .unwrap();
    let request = || ListParametersRequest {
        prefixes: vec![],
        depth: 0,
    };
    let answered = |list: &Client<_, _>| {
        let mut n = 0;
        while let Ok(Some(_)) = list.receive_response() {
            n += 1;
        }
        n
    };

    // Discovery: ask until an answer comes back, then let the stragglers be answered.
    let start = Instant::now();
    loop {
        assert!(
            start.elapsed() < DISCOVERY_TIMEOUT,
            "list_parameters never answered"
        );
        list.send_request(request()).expect("a request");
        std::thread::sleep(Duration::from_millis(50));
        transport.poll_parameters();
        if answered(&list) > 0 {
            break;
        }
    }
    for _ in 0..10 {
        std::thread::sleep(Duration::from_millis(50));
        transport.poll_parameters();
        answered(&list);
    }

    // More requests than a turn answers, all arrived before the turn.
    let burst = MAX_REQUESTS_PER_POLL + 8;
    for _ in 0..burst {
        list.send_request(request()).expect("a request");
    }
    std::thread::sleep(Duration::from_secs(1));
    transport.poll_parameters();
    let t0 = Instant::now();
    transport.wait(t0 + Duration::from_secs(30));
    let waited = t0.elapsed();
    assert!(
        waited < Duration::from_secs(10),
        "the wait slept {waited:?} with requests left unanswered"
    );
    transport.poll_parameters();
    let (start, mut got) = (Instant::now(), 0);
    while got < burst && start.elapsed() < Duration::from_secs(10) {
        got += answered(&list);
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(got, burst, "every request of the burst answered");
}
