//! The DDS test peer of the `node_*` tests, one copy: the built `cloth_node` started as a
//! process and a `ros2-client` peer in its own participant, on loopback in a leased private
//! domain (`support::domain`). Each node runs in a namespace unique to this run, so two runs
//! (or two tests) never read each other's topics, and diagnostics are read per node. Every wait
//! is bounded. A test crate using it declares `mod support;` too.
#![allow(dead_code)]

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{mpsc, Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use crate::support::Domain;
use cloth_sim::ros::dds::context::{DdsSettings, DiscoveryRange};
use cloth_sim::ros::dds::parameters::ParameterValue;
use cloth_sim::ros::dds::qos;
use cloth_sim::ros::msgs::diagnostic_msgs::DiagnosticArray;
use cloth_sim::ros::msgs::sensor_msgs::PointCloud2;
use cloth_sim::ros::msgs::RosMessage;
use ros2_client::{
    parameters::raw,
    rcl_interfaces::{
        GetParametersRequest, GetParametersResponse, SetParametersRequest, SetParametersResponse,
    },
    Client, Context, Message, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    ServiceMapping, ServiceTypeName, Subscription,
};

/// How long the node may take to say it is ready.
pub const READY_TIMEOUT: Duration = Duration::from_secs(30);
/// One service call attempt (discovery may lose the first requests).
const CALL_TIMEOUT: Duration = Duration::from_secs(2);
const CALL_ATTEMPTS: usize = 10;

/// A namespace unique to this run: `/<tag>_p<pid>`.
pub fn unique_ns(tag: &str) -> String {
    format!("/{tag}_p{}", std::process::id())
}

/// The node process; killed on drop if still running.
pub struct NodeProcess {
    child: Child,
    lines: Arc<Mutex<Vec<String>>>,
    ready: mpsc::Receiver<()>,
    ns: String,
    name: String,
}

impl NodeProcess {
    /// Starts `cloth_node` in `domain` with `ros_args` after `--ros-args`, DDS on loopback.
    /// Without a `__ns:=` among them the node gets a namespace unique to this run (see
    /// [`unique_ns`]).
    pub fn start(domain: &Domain, ros_args: &[&str]) -> NodeProcess {
        Self::start_with_env(
            domain,
            ros_args,
            &[
                ("ROS_AUTOMATIC_DISCOVERY_RANGE", Some("LOCALHOST")),
                ("ROS_LOCALHOST_ONLY", Some("1")),
            ],
        )
    }

    /// As [`start`](Self::start), with the discovery variables given by `env` (`None`: unset).
    /// Callers keep DDS on loopback.
    pub fn start_with_env(
        domain: &Domain,
        ros_args: &[&str],
        env: &[(&str, Option<&str>)],
    ) -> NodeProcess {
        static N: AtomicUsize = AtomicUsize::new(0);
        let value = |key: &str| {
            ros_args
                .iter()
                .find_map(|a| a.strip_prefix(key))
                .map(str::to_string)
        };
        let ns = value("__ns:=")
            .unwrap_or_else(|| unique_ns(&format!("t{}", N.fetch_add(1, Ordering::SeqCst))));
        let name = value("__node:=").unwrap_or_else(|| "cloth_sim".into());
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_cloth_node"));
        cmd.arg("--ros-args").args(ros_args);
        if value("__ns:=").is_none() {
            cmd.args(["-r", &format!("__ns:={ns}")]);
        }
        cmd.env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .env_remove("ROS_LOCALHOST_ONLY");
        for (name, value) in env {
            match value {
                Some(v) => cmd.env(name, v),
                None => cmd.env_remove(name),
            };
        }
        let mut child = cmd
            .env("ROS_DOMAIN_ID", domain.id.to_string())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("cloth_node starts");
        let stderr = child.stderr.take().expect("piped stderr");
        let lines = Arc::new(Mutex::new(Vec::new()));
        let (tx, ready) = mpsc::channel();
        let sink = Arc::clone(&lines);
        thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if line.contains("cloth_node ready") {
                    let _ = tx.send(());
                }
                eprintln!("  node| {line}");
                sink.lock().unwrap().push(line);
            }
        });
        NodeProcess {
            child,
            lines,
            ready,
            ns,
            name,
        }
    }

    /// The node's namespace (`/t0_p123`).
    pub fn ns(&self) -> &str {
        &self.ns
    }

    /// The node's fully qualified name (`/t0_p123/cloth_sim`).
    pub fn fqn(&self) -> String {
        format!("{}/{}", self.ns.trim_end_matches('/'), self.name)
    }

    /// A topic name relative to the node's namespace (`cloth/points` -> `/t0_p123/cloth/points`).
    pub fn topic(&self, relative: &str) -> String {
        format!("{}/{relative}", self.ns.trim_end_matches('/'))
    }

    /// A demo `/tf` frame: the namespace is its prefix (`t0_p123/pelvis`).
    pub fn frame(&self, joint: &str) -> String {
        format!("{}/{joint}", self.ns.trim_matches('/'))
    }

    /// Blocks until the node logged `cloth_node ready`; panics (with its log) otherwise.
    pub fn wait_ready(&mut self) {
        if self.ready.recv_timeout(READY_TIMEOUT).is_err() {
            let status = self.child.try_wait().ok().flatten();
            panic!(
                "cloth_node not ready after {READY_TIMEOUT:?} (exit: {status:?}); log:\n{}",
                self.log()
            );
        }
    }

    /// Everything the node wrote to stderr so far.
    pub fn log(&self) -> String {
        self.lines.lock().unwrap().join("\n")
    }

    /// Process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Sends SIGTERM and waits up to `timeout` for the exit.
    pub fn terminate(&mut self, timeout: Duration) -> Option<(ExitStatus, Duration)> {
        let start = Instant::now();
        unsafe_kill(self.child.id(), "TERM");
        while start.elapsed() < timeout {
            if let Ok(Some(status)) = self.child.try_wait() {
                return Some((status, start.elapsed()));
            }
            thread::sleep(Duration::from_millis(10));
        }
        None
    }
}

/// `kill -SIG pid` through the `kill` utility (no libc dependency in the tests).
fn unsafe_kill(pid: u32, signal: &str) {
    let _ = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(pid.to_string())
        .status();
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A peer node in its own participant.
pub struct Peer {
    pub rt: tokio::runtime::Runtime,
    _ctx: Context,
    pub node: Node,
}

impl Peer {
    /// A peer node named `<name>_p<pid>` in `domain`.
    pub fn new(domain: &Domain, name: &str) -> Peer {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .unwrap();
        let ctx = DdsSettings {
            domain_id: domain.id,
            discovery_range: DiscoveryRange::Localhost,
            ignored_static_peers: None,
        }
        .create_context()
        .expect("peer context");
        let mut node = ctx
            .new_node(
                NodeName::new("/", &format!("{name}_p{}", std::process::id())).unwrap(),
                NodeOptions::new().start_parameter_services(false),
            )
            .unwrap();
        rt.spawn(node.spinner().unwrap().spin());
        Peer {
            rt,
            _ctx: ctx,
            node,
        }
    }

    /// Subscribes to the absolute topic `name`.
    pub fn subscribe<M: RosMessage + 'static>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Subscription<M> {
        let topic = self
            .node
            .create_topic(&Name::parse(name).unwrap(), M::message_type_name(), &qos)
            .unwrap();
        self.node.create_subscription(&topic, Some(qos)).unwrap()
    }

    /// Advertises the absolute topic `name`.
    pub fn advertise<M: RosMessage>(&mut self, name: &str, qos: QosProfile) -> Publisher<M> {
        let topic = self
            .node
            .create_topic(&Name::parse(name).unwrap(), M::message_type_name(), &qos)
            .unwrap();
        self.node.create_publisher(&topic, Some(qos)).unwrap()
    }

    /// A client of the service `<node_fqn>/<service>`.
    pub fn client<Req, Resp>(
        &mut self,
        node_fqn: &str,
        service: &str,
        pkg: &str,
        ty: &str,
    ) -> Client<Req, Resp>
    where
        Req: Message + Clone + 'static,
        Resp: Message + 'static,
    {
        self.node
            .create_client(
                ServiceMapping::Enhanced,
                &Name::new(node_fqn, service).unwrap(),
                &ServiceTypeName::new(pkg, ty),
                qos::services(),
                qos::services(),
            )
            .unwrap()
    }

    /// Calls `client`, retrying while discovery settles.
    pub fn call<Req, Resp>(&self, client: &Client<Req, Resp>, request: Req) -> Resp
    where
        Req: Message + Clone + 'static,
        Resp: Message + 'static,
    {
        self.rt.block_on(async {
            for _ in 0..CALL_ATTEMPTS {
                if let Ok(Ok(response)) =
                    tokio::time::timeout(CALL_TIMEOUT, client.async_call_service(request.clone()))
                        .await
                {
                    return response;
                }
            }
            panic!("no response after {CALL_ATTEMPTS} attempts");
        })
    }
}

/// Waits (bounded) until `sub` has matched a publisher: only then can a reliable, volatile
/// reader tell that nothing was sent. False on timeout.
pub fn wait_matched<M: 'static>(peer: &Peer, sub: &Subscription<M>, timeout: Duration) -> bool {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if sub.get_publisher_count(&peer.node) > 0 {
            return true;
        }
        thread::sleep(Duration::from_millis(10));
    }
    false
}

/// The next status of the node `fqn` on `/diagnostics` (other nodes publish there too) for
/// which `pred` holds, within `timeout`, as key -> value.
pub fn node_diag(
    sub: &Subscription<DiagnosticArray>,
    fqn: &str,
    timeout: Duration,
    pred: impl FnMut(&HashMap<String, String>) -> bool,
) -> Option<HashMap<String, String>> {
    node_status(sub, fqn, timeout, pred).map(|(values, _)| values)
}

/// As [`node_diag`], with the message's stamp: the stamp of the node's last frame (or its
/// clock before the first), a time a test can compare the stamps of clouds with.
pub fn node_status(
    sub: &Subscription<DiagnosticArray>,
    fqn: &str,
    timeout: Duration,
    mut pred: impl FnMut(&HashMap<String, String>) -> bool,
) -> Option<(HashMap<String, String>, f64)> {
    let name = format!("{fqn}:");
    let start = Instant::now();
    while start.elapsed() < timeout {
        let Some(d) = next(sub, timeout.saturating_sub(start.elapsed())) else {
            break;
        };
        for s in d.status.iter().filter(|s| s.name.starts_with(&name)) {
            let values: HashMap<String, String> = s
                .values
                .iter()
                .map(|kv| (kv.key.clone(), kv.value.clone()))
                .collect();
            if pred(&values) {
                return Some((values, d.header.stamp.as_secs_f64()));
            }
        }
    }
    None
}

/// A diagnostics counter as a number (panics, naming it, when it is missing or not one).
pub fn count(values: &HashMap<String, String>, key: &str) -> u64 {
    values
        .get(key)
        .unwrap_or_else(|| panic!("diagnostics lack {key}"))
        .parse()
        .unwrap_or_else(|e| panic!("{key}: {e}"))
}

/// The next message of `sub` within `timeout`.
pub fn next<M: 'static + serde::de::DeserializeOwned>(
    sub: &Subscription<M>,
    timeout: Duration,
) -> Option<M> {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if let Ok(Some((m, _))) = sub.take() {
            return Some(m);
        }
        thread::sleep(Duration::from_millis(2));
    }
    None
}

/// The first message of `sub` within `timeout` for which `pred` holds.
pub fn next_where<M: 'static + serde::de::DeserializeOwned>(
    sub: &Subscription<M>,
    timeout: Duration,
    mut pred: impl FnMut(&M) -> bool,
) -> Option<M> {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if let Some(m) = next(sub, timeout.saturating_sub(start.elapsed())) {
            if pred(&m) {
                return Some(m);
            }
        }
    }
    None
}

/// Drops whatever is queued on `sub`.
pub fn drain<M: 'static + serde::de::DeserializeOwned>(sub: &Subscription<M>) -> usize {
    let mut n = 0;
    while let Ok(Some(_)) = sub.take() {
        n += 1;
    }
    n
}

/// The cloud's float32 field `name`, one value per point.
pub fn field(cloud: &PointCloud2, name: &str) -> Vec<f32> {
    cloud
        .read_f32_field(name)
        .unwrap_or_else(|e| panic!("field {name}: {e:?}"))
}

/// Mean of the cloud's x, y, z.
pub fn centroid(cloud: &PointCloud2) -> [f32; 3] {
    let n = cloud.width.max(1) as f32;
    let mean = |v: Vec<f32>| v.iter().sum::<f32>() / n;
    [
        mean(field(cloud, "x")),
        mean(field(cloud, "y")),
        mean(field(cloud, "z")),
    ]
}

/// True if every point is finite.
pub fn all_finite(cloud: &PointCloud2) -> bool {
    ["x", "y", "z"]
        .iter()
        .all(|f| field(cloud, f).iter().all(|v| v.is_finite()))
}

/// The parameter as a wire `Parameter`.
pub fn param(name: &str, value: ParameterValue) -> raw::Parameter {
    raw::Parameter {
        name: name.to_string(),
        value: ParameterValue::to_wire(Some(&value)),
    }
}

/// Parameter clients of one node.
pub struct ParamClients {
    pub get: Client<GetParametersRequest, GetParametersResponse>,
    pub set: Client<SetParametersRequest, SetParametersResponse>,
}

impl ParamClients {
    pub fn new(peer: &mut Peer, node_fqn: &str) -> ParamClients {
        ParamClients {
            get: peer.client(
                node_fqn,
                "get_parameters",
                "rcl_interfaces",
                "GetParameters",
            ),
            set: peer.client(
                node_fqn,
                "set_parameters",
                "rcl_interfaces",
                "SetParameters",
            ),
        }
    }

    pub fn get(&self, peer: &Peer, name: &str) -> Option<ParameterValue> {
        let r = peer.call(
            &self.get,
            GetParametersRequest {
                names: vec![name.to_string()],
            },
        );
        assert_eq!(r.values.len(), 1);
        ParameterValue::from_wire(r.values[0].clone()).expect("a known type code")
    }

    /// Sets one parameter: `Ok(())` or the refusal's reason.
    pub fn set(&self, peer: &Peer, name: &str, value: ParameterValue) -> Result<(), String> {
        let r = peer.call(
            &self.set,
            SetParametersRequest {
                parameter: vec![param(name, value)],
            },
        );
        assert_eq!(r.results.len(), 1);
        if r.results[0].successful {
            Ok(())
        } else {
            Err(r.results[0].reason.clone())
        }
    }
}
