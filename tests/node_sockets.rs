//! With `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` or `ROS_LOCALHOST_ONLY=1`, every socket of the
//! node is bound to 127.0.0.1: read from `/proc/PID/fd` and `/proc/net/udp{,6}` of the running
//! node, after a peer on this host has discovered it and received its clouds (so the sockets
//! are the ones in use, not a node that cannot talk).
//!
//! RustDDS 0.15.1 binds its unicast listeners and its sender to 0.0.0.0 and opens multicast
//! listeners on 0.0.0.0 whatever `with_only_networks` says; this test fails on that build and
//! passes with `patches/rustdds/0020-bind-loopback-only.patch`.

mod node_support;
mod support;

use std::collections::HashSet;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr};

use cloth_sim::ros::dds::qos;
use cloth_sim::ros::msgs::sensor_msgs::PointCloud2;
use node_support::{next, NodeProcess, Peer};

/// Local (address, port) of every UDP socket held by process `pid`.
fn udp_sockets(pid: u32) -> Vec<(IpAddr, u16)> {
    let mut inodes = HashSet::new();
    for fd in std::fs::read_dir(format!("/proc/{pid}/fd")).expect("/proc/PID/fd") {
        let Ok(link) = std::fs::read_link(fd.unwrap().path()) else {
            continue;
        };
        let link = link.to_string_lossy().to_string();
        if let Some(inode) = link
            .strip_prefix("socket:[")
            .and_then(|r| r.strip_suffix(']'))
        {
            inodes.insert(inode.parse::<u64>().unwrap());
        }
    }
    let mut out = Vec::new();
    for table in ["/proc/net/udp", "/proc/net/udp6"] {
        let Ok(text) = std::fs::read_to_string(table) else {
            continue;
        };
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split_whitespace().collect();
            if !inodes.contains(&f[9].parse::<u64>().unwrap()) {
                continue;
            }
            let (ip, port) = f[1].split_once(':').unwrap();
            let port = u16::from_str_radix(port, 16).unwrap();
            out.push((proc_ip(ip), port));
        }
    }
    out
}

/// An address as `/proc/net/udp` prints it: 32-bit words in host (little-endian) order.
fn proc_ip(hex: &str) -> IpAddr {
    let words: Vec<u32> = (0..hex.len() / 8)
        .map(|i| u32::from_str_radix(&hex[8 * i..8 * i + 8], 16).unwrap())
        .collect();
    if words.len() == 1 {
        IpAddr::V4(Ipv4Addr::from(words[0].swap_bytes()))
    } else {
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        IpAddr::V6(Ipv6Addr::from(<[u8; 16]>::try_from(bytes).unwrap()))
    }
}

#[test]
fn proc_addresses_are_decoded() {
    assert_eq!(proc_ip("0100007F"), IpAddr::V4(Ipv4Addr::LOCALHOST));
    assert_eq!(proc_ip("00000000"), IpAddr::V4(Ipv4Addr::UNSPECIFIED));
    assert_eq!(
        proc_ip("00000000000000000000000001000000"),
        IpAddr::V6(Ipv6Addr::LOCALHOST)
    );
}

fn check_bound_to_loopback(env: &[(&str, Option<&str>)]) {
    let domain = support::domain::domain();
    let mut node = NodeProcess::start_with_env(&domain, &[], env);
    node.wait_ready();
    let mut peer = Peer::new(&domain, "socket_peer");
    let points = peer.subscribe::<PointCloud2>(&node.topic("cloth/points"), qos::reliable(5));
    assert!(
        next(&points, std::time::Duration::from_secs(20)).is_some(),
        "no cloud from the node; log:\n{}",
        node.log()
    );
    let sockets = udp_sockets(node.pid());
    assert!(sockets.len() >= 3, "too few UDP sockets: {sockets:?}");
    let open: Vec<_> = sockets
        .iter()
        .filter(|(ip, _)| *ip != IpAddr::V4(Ipv4Addr::LOCALHOST))
        .collect();
    assert!(
        open.is_empty(),
        "sockets not bound to 127.0.0.1 with {env:?}: {open:?} (all: {sockets:?})"
    );
}

#[test]
fn localhost_discovery_range_binds_every_socket_to_loopback() {
    check_bound_to_loopback(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", Some("LOCALHOST"))]);
}

#[test]
fn localhost_only_binds_every_socket_to_loopback() {
    check_bound_to_loopback(&[("ROS_LOCALHOST_ONLY", Some("1"))]);
}
