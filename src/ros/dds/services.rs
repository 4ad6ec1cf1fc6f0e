//! The node's own services: `~/reset` (`std_srvs/srv/Trigger`) and `~/pause`
//! (`std_srvs/srv/SetBool`), plus the non-blocking service plumbing the parameter server
//! shares.
//!
//! The wire types mirror std_srvs (Jazzy) field for field. An empty request still carries one
//! byte, `structure_needs_at_least_one_member`, because IDL forbids empty structures.
//!
//! [`ControlServices::poll`] takes whatever requests are pending and hands each to the node
//! loop as a [`ControlRequest`]; the loop acts on it and returns the [`Reply`]. Nothing waits.

use log::warn;
use ros2_client::{Message, Node, Server, ServiceMapping, ServiceTypeName};
use serde::{Deserialize, Serialize};

use super::{names, qos};
use crate::ros::args::NameResolver;

/// `std_srvs/srv/Trigger` request (empty).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerRequest {
    /// Placeholder byte of an empty IDL structure.
    pub structure_needs_at_least_one_member: u8,
}
impl Message for TriggerRequest {}

/// `std_srvs/srv/Trigger` response.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerResponse {
    /// Whether the action ran.
    pub success: bool,
    /// Informational, e.g. for error messages.
    pub message: String,
}
impl Message for TriggerResponse {}

/// `std_srvs/srv/SetBool` request.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetBoolRequest {
    /// The value to set.
    pub data: bool,
}
impl Message for SetBoolRequest {}

/// `std_srvs/srv/SetBool` response.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetBoolResponse {
    /// Whether the value was set.
    pub success: bool,
    /// Informational, e.g. for error messages.
    pub message: String,
}
impl Message for SetBoolResponse {}

/// Could not create a service.
#[derive(Debug, thiserror::Error)]
pub enum ServiceSetupError {
    /// The node's name does not make a valid service name.
    #[error("cannot name service {service:?} of node {node:?}: {reason}")]
    Name {
        /// The node's fully qualified name.
        node: String,
        /// The service's base name.
        service: String,
        /// Why.
        reason: String,
    },
    /// DDS refused to create a reader or writer.
    #[error("cannot create a service: {0}")]
    Create(#[from] ros2_client::CreateError),
}

/// Requests taken from one service per poll, so a flood of requests cannot hold up the loop.
pub const MAX_REQUESTS_PER_POLL: usize = 32;

/// The name resolver of `node` itself, with no remap rules: what a service of a node built
/// without a command line is named by.
pub fn plain_resolver(node: &Node) -> Result<NameResolver, ServiceSetupError> {
    let name = node.fully_qualified_name();
    let base = name.rsplit('/').next().unwrap_or_default().to_string();
    NameResolver::new(&base, node.namespace(), &Default::default()).map_err(|e| {
        ServiceSetupError::Name {
            node: name.clone(),
            service: String::new(),
            reason: e.to_string(),
        }
    })
}

/// Creates the service `service` (`~/reset`, a relative or an absolute name), resolved and
/// remapped by `resolver` as rcl resolves a service name (`-r ~/reset:=/x`,
/// `-r rosservice://...`), with the services QoS and the Enhanced mapping Fast DDS uses.
pub fn create_service<Req, Resp>(
    node: &mut Node,
    resolver: &NameResolver,
    service: &str,
    package: &str,
    type_name: &str,
) -> Result<Server<Req, Resp>, ServiceSetupError>
where
    Req: Message + Clone + 'static,
    Resp: Message + 'static,
{
    let name_error = |reason: String| ServiceSetupError::Name {
        node: resolver.fully_qualified_node_name(),
        service: service.to_string(),
        reason,
    };
    // An absolute name: ros2-client would prefix a relative one with the namespace only.
    let resolved = resolver
        .resolve_service(service)
        .map_err(|e| name_error(e.to_string()))?;
    let name = names::absolute(&resolved).map_err(|e| name_error(e.to_string()))?;
    Ok(node.create_server(
        ServiceMapping::Enhanced,
        &name,
        &ServiceTypeName::new(package, type_name),
        qos::services(),
        qos::services(),
    )?)
}

/// Answers the pending requests of `server` with `answer`, without blocking. Returns how many
/// were answered.
pub fn serve<Req, Resp>(server: &Server<Req, Resp>, mut answer: impl FnMut(Req) -> Resp) -> usize
where
    Req: Message + 'static,
    Resp: Message + 'static,
{
    let mut answered = 0;
    for _ in 0..MAX_REQUESTS_PER_POLL {
        match server.receive_request() {
            Ok(Some((id, request))) => {
                answered += 1;
                if let Err(e) = server.send_response(id, answer(request)) {
                    warn!("cannot send a service response: {e:?}");
                }
            }
            Ok(None) => break,
            Err(e) => warn!("dropping a malformed service request: {e:?}"),
        }
    }
    answered
}

/// A request the node loop must act on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlRequest {
    /// `~/reset`: put the cloth back on the current body.
    Reset,
    /// `~/pause` with `data`: `true` pauses the simulation, `false` resumes it.
    Pause(bool),
}

/// The node loop's answer to a [`ControlRequest`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Reply {
    /// Whether the request was carried out.
    pub success: bool,
    /// Informational text for the caller.
    pub message: String,
}

impl Reply {
    /// Carried out.
    pub fn ok(message: impl Into<String>) -> Self {
        Reply {
            success: true,
            message: message.into(),
        }
    }

    /// Not carried out, and why.
    pub fn failed(message: impl Into<String>) -> Self {
        Reply {
            success: false,
            message: message.into(),
        }
    }
}

/// `~/reset` and `~/pause`.
pub struct ControlServices {
    reset: Server<TriggerRequest, TriggerResponse>,
    pause: Server<SetBoolRequest, SetBoolResponse>,
    saturated: bool,
}

/// Registers `server` with `registry`: a request arriving makes the poll return.
pub fn register<Req, Resp>(
    server: &mut Server<Req, Resp>,
    registry: &rustdds::mio1::Registry,
) -> std::io::Result<()>
where
    Req: Message + 'static,
    Resp: Message + 'static,
{
    use rustdds::mio1::{event::Source, Interest, Token};
    Source::register(server, registry, Token(0), Interest::READABLE)
}

impl ControlServices {
    /// Creates both services on `node`, named after the node (no remaps).
    pub fn new(node: &mut Node) -> Result<Self, ServiceSetupError> {
        let resolver = plain_resolver(node)?;
        Self::with_names(node, &resolver)
    }

    /// Creates both services on `node`, `~/reset` and `~/pause` resolved by `resolver` (the
    /// node's name, namespace and `-r` rules).
    pub fn with_names(node: &mut Node, resolver: &NameResolver) -> Result<Self, ServiceSetupError> {
        Ok(ControlServices {
            reset: create_service(node, resolver, "~/reset", "std_srvs", "Trigger")?,
            pause: create_service(node, resolver, "~/pause", "std_srvs", "SetBool")?,
            saturated: false,
        })
    }

    /// Registers both services with `registry` (see [`register`]).
    pub fn register(&mut self, registry: &rustdds::mio1::Registry) -> std::io::Result<()> {
        register(&mut self.reset, registry)?;
        register(&mut self.pause, registry)
    }

    /// Whether the last poll stopped at its bound, so requests may still be waiting: a
    /// request's wake-up is consumed by the first take, so the next poll must not wait for one.
    pub fn saturated(&self) -> bool {
        self.saturated
    }

    /// Hands each pending request to `handle` and sends its reply. Never blocks; returns the
    /// number of requests handled.
    pub fn poll(&mut self, mut handle: impl FnMut(ControlRequest) -> Reply) -> usize {
        let resets = serve(&self.reset, |_| {
            let reply = handle(ControlRequest::Reset);
            TriggerResponse {
                success: reply.success,
                message: reply.message,
            }
        });
        let pauses = serve(&self.pause, |req| {
            let reply = handle(ControlRequest::Pause(req.data));
            SetBoolResponse {
                success: reply.success,
                message: reply.message,
            }
        });
        self.saturated = resets == MAX_REQUESTS_PER_POLL || pauses == MAX_REQUESTS_PER_POLL;
        resets + pauses
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CDR of an empty request is its one placeholder byte after the encapsulation header;
    /// of `SetBool` the one bool. Checked against the layout rclpy sends.
    fn cdr<T: serde::Serialize>(value: &T) -> Vec<u8> {
        use rustdds::no_key::SerializerAdapter;
        rustdds::CDRSerializerAdapter::<T>::to_bytes(value)
            .unwrap()
            .to_vec()
    }

    #[test]
    fn request_layouts() {
        assert_eq!(cdr(&TriggerRequest::default()), [0]);
        assert_eq!(cdr(&SetBoolRequest { data: true }), [1]);
        let reply = SetBoolResponse {
            success: true,
            message: "ok".into(),
        };
        let bytes = cdr(&reply);
        // bool, 3 bytes padding, u32 length 3 (with NUL), "ok\0".
        assert_eq!(bytes, [1, 0, 0, 0, 3, 0, 0, 0, b'o', b'k', 0]);
    }
}
