//! Endpoints as the network programs take them: `tcp/HOST:PORT`.

use std::net::{SocketAddr, ToSocketAddrs};

/// A `tcp/HOST:PORT` endpoint, resolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Endpoint(pub SocketAddr);

/// Parses `tcp/HOST:PORT` (clap value parser: a bad endpoint is a usage error).
pub fn parse(s: &str) -> Result<Endpoint, String> {
    let Some(addr) = s.strip_prefix("tcp/") else {
        return Err(format!("{s:?}: expected tcp/HOST:PORT"));
    };
    addr.to_socket_addrs()
        .map_err(|e| format!("{s:?}: {e}"))?
        .next()
        .map(Endpoint)
        .ok_or_else(|| format!("{s:?}: no address"))
}
