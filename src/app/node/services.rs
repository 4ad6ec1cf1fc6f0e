//! `~/reset` and `~/pause`.

use std::time::Instant;

use log::info;

use super::transport::{Outlet, Transport};
use super::Node;
use crate::ros::dds::services::{ControlRequest, Reply};

impl<T: Transport, O: Outlet> Node<T, O> {
    /// Answers the pending `~/reset` and `~/pause` requests.
    pub(super) fn serve_control(&mut self) {
        let Node {
            transport,
            driver,
            out,
            outlet,
            ..
        } = self;
        transport.poll_control(&mut |request| match request {
            ControlRequest::Reset => {
                out.sample_received = Instant::now();
                if driver.reset(&mut |e, s| out.emit(outlet, e, s)) {
                    info!("cloth reset onto the body");
                    Reply::ok("cloth reset onto the current body")
                } else {
                    Reply::failed("no skeleton received yet: nothing to reset onto")
                }
            }
            ControlRequest::Pause(p) => {
                driver.set_paused(p);
                info!("{}", if p { "paused" } else { "resumed" });
                Reply::ok(if p { "paused" } else { "running" })
            }
        });
    }
}
