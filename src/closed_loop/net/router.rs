//! A Zenoh router between plants and clouds on different machines.
//!
//! Plants and clouds both connect to it; it forwards queries and replies
//! by key expression, so neither needs to reach the other directly. It
//! runs with the same settings as the link (TLS, bounds, no scouting), so a
//! deployment needs no separate Zenoh installation.

use std::time::Duration;

use zenoh::Wait;

use super::NetError;
use super::config::{LinkConfig, Role};

/// A running router; dropping it closes it.
#[derive(Debug)]
pub struct Router {
    zenoh: zenoh::Session,
}

impl Router {
    /// Listen on the link's endpoints (and connect to other routers in
    /// `link.connect`) until dropped.
    pub fn start(link: &LinkConfig) -> Result<Router, NetError> {
        let config = link.zenoh(Role::Router, Duration::from_secs(10))?;
        let zenoh = zenoh::open(config)
            .wait()
            .map_err(NetError::zenoh("open router"))?;
        Ok(Router { zenoh })
    }

    /// The Zenoh session (for its id and links, e.g. in a log line).
    pub fn zenoh(&self) -> &zenoh::Session {
        &self.zenoh
    }
}
