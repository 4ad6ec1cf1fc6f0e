//! `LOCALHOST` discovery over real DDS: a peer on this host is found, and everything it
//! learns about our endpoints points at the loopback interface only.
//!
//! A leased private domain per test (`support::domain`), every wait under a timeout.

mod support;

use std::time::{Duration, Instant};

use cloth_sim::ros::dds::context::{DdsSettings, DiscoveryRange};
use cloth_sim::ros::dds::qos::{self, NonBlockingPublisher, PublishOutcome};
use ros2_client::{MessageTypeName, Name, NodeName, NodeOptions};

const DISCOVERY_TIMEOUT: Duration = Duration::from_secs(20);

fn localhost_context(domain: &support::Domain) -> ros2_client::Context {
    DdsSettings {
        domain_id: domain.id,
        discovery_range: DiscoveryRange::Localhost,
        ignored_static_peers: None,
    }
    .create_context()
    .expect("DDS context on loopback")
}

#[test]
fn localhost_range_advertises_only_loopback_and_delivers() {
    let domain = support::domain();
    let ours = localhost_context(&domain);
    let peer = localhost_context(&domain);
    let mut node = ours
        .new_node(
            NodeName::new("/dds_test", "loopback_probe").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let mut peer_node = peer
        .new_node(
            NodeName::new("/dds_test", "loopback_peer").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let name = Name::new("/dds_test", "loopback_probe_topic").unwrap();
    let ty = MessageTypeName::new("std_msgs", "String");
    let topic = node
        .create_topic(&name, ty.clone(), &qos::reliable(10))
        .unwrap();
    let publisher =
        NonBlockingPublisher::<String>::create(&mut node, &topic, qos::reliable(10)).unwrap();
    let peer_topic = peer_node
        .create_topic(&name, ty, &qos::reliable(10))
        .unwrap();
    let subscription = peer_node
        .create_subscription::<String>(&peer_topic, Some(qos::reliable(10)))
        .unwrap();

    // Publish until the peer has received a sample (discovery takes a moment).
    let start = Instant::now();
    let mut received = None;
    while received.is_none() && start.elapsed() < DISCOVERY_TIMEOUT {
        assert_eq!(publisher.publish("aloha".to_string()), PublishOutcome::Sent);
        std::thread::sleep(Duration::from_millis(50));
        received = subscription.take().unwrap().map(|(msg, _)| msg);
    }
    assert_eq!(
        received.as_deref(),
        Some("aloha"),
        "peer on localhost never received"
    );
    assert_eq!(publisher.dropped() + publisher.failed(), 0);

    let advertised: Vec<_> = peer
        .domain_participant()
        .discovered_writers()
        .into_iter()
        .filter(|w| w.publication_topic_data.topic_name == "rt/dds_test/loopback_probe_topic")
        .flat_map(|w| w.writer_proxy.unicast_locator_list)
        .collect();
    assert!(!advertised.is_empty(), "the writer advertised no locator");
    assert!(
        advertised.iter().all(|l| l.is_loopback()),
        "a non-loopback locator was advertised: {advertised:?}"
    );
}

/// A reliable writer capped at one unacknowledged sample: a burst of large samples written
/// back to back outruns the peer's acknowledgements, and the writes that do not fit return
/// at once as counted drops instead of waiting.
#[test]
fn full_window_drops_and_counts_instead_of_blocking() {
    let domain = support::domain();
    let ours = localhost_context(&domain);
    let peer = localhost_context(&domain);
    let mut node = ours
        .new_node(
            NodeName::new("/dds_test", "window_probe").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let mut peer_node = peer
        .new_node(
            NodeName::new("/dds_test", "window_peer").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let name = Name::new("/dds_test", "window_probe_topic").unwrap();
    let ty = MessageTypeName::new("std_msgs", "String");
    let relative = Name::parse("window_probe_topic").unwrap();
    assert!(qos::windowed_topic(&ours, &relative, &ty, &qos::reliable(10), 1).is_err());

    let topic = qos::windowed_topic(&ours, &name, &ty, &qos::reliable(10), 1).unwrap();
    let publisher =
        NonBlockingPublisher::<String>::create(&mut node, &topic, qos::reliable(10)).unwrap();
    let peer_topic = peer_node
        .create_topic(&name, ty, &qos::reliable(10))
        .unwrap();
    let subscription = peer_node
        .create_subscription::<String>(&peer_topic, Some(qos::reliable(10)))
        .unwrap();

    // Matched once the peer has a sample.
    let start = Instant::now();
    let mut matched = false;
    while !matched && start.elapsed() < DISCOVERY_TIMEOUT {
        publisher.publish("ping".to_string());
        std::thread::sleep(Duration::from_millis(50));
        matched = subscription.take().unwrap().is_some();
    }
    assert!(matched, "peer never received");

    let before = (publisher.sent(), publisher.dropped());
    let big = "x".repeat(256 * 1024);
    let outcomes: Vec<PublishOutcome> = (0..50).map(|_| publisher.publish(big.clone())).collect();
    let dropped = outcomes
        .iter()
        .filter(|o| **o == PublishOutcome::DroppedWindowFull)
        .count() as u64;
    assert!(
        dropped > 0,
        "no write hit the one-sample window: {outcomes:?}"
    );
    assert_eq!(publisher.dropped() - before.1, dropped);
    assert_eq!(publisher.sent() - before.0 + dropped, 50);
    assert_eq!(publisher.failed(), 0);
}

/// A node that publishes `/tf` and also listens to it (cloth_node with its demo dancer): with
/// `qos::tf_subscription()` the node's own reader never fills the writer's window, so the
/// writes keep going out. (A reliable reader of the same `Context` is never seen to
/// acknowledge, and the writer would refuse every write after the first `window`.)
#[test]
fn own_tf_subscription_does_not_stall_the_tf_publisher() {
    let domain = support::domain();
    let ctx = localhost_context(&domain);
    let mut node = ctx
        .new_node(
            NodeName::new("/dds_test", "tf_self_probe").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let name = Name::new("/dds_test", "tf_self_probe_topic").unwrap();
    let ty = MessageTypeName::new("std_msgs", "String");
    let window = 4;
    let topic = qos::windowed_topic(&ctx, &name, &ty, &qos::tf(), window).unwrap();
    let _own = node
        .create_subscription::<String>(&topic, Some(qos::tf_subscription()))
        .unwrap();
    let publisher = NonBlockingPublisher::<String>::create(&mut node, &topic, qos::tf()).unwrap();
    // Paced like a slow TF stream, so only a stuck window (not the send backlog) can refuse.
    let outcomes: Vec<PublishOutcome> = (0..5 * window)
        .map(|_| {
            std::thread::sleep(Duration::from_millis(20));
            publisher.publish("transform".to_string())
        })
        .collect();
    assert!(
        outcomes.iter().all(|o| *o == PublishOutcome::Sent),
        "{outcomes:?}"
    );
}
