//! Settings of the network link and the Zenoh configuration they become.
//!
//! Both programs run Zenoh with explicit endpoints and no scouting (neither
//! multicast nor gossip), so nothing is discovered behind the user's back
//! and tests need no outside server: the cloud listens (a Zenoh *peer*),
//! each plant connects to it (a Zenoh *client*), or both connect as clients
//! to a Zenoh router between them ([`Router`](super::Router)).
//! The transport is tuned for ciphertext-sized messages: every message is
//! fragmented into 64 KiB batches, the defragmentation bound follows
//! [`LinkConfig::max_body`], and blocked senders give up after the request
//! timeout instead of Zenoh's own.

use std::time::Duration;

use super::keys::{CloudNameError, check_cloud_name};
use super::message::HEADER_BYTES;
use super::tls::{TlsError, TlsFiles};

/// Default cloud name in key expressions (`flatcrypt/cloud/...`).
pub const DEFAULT_CLOUD: &str = "cloud";
/// Default bound on one message body: above the evaluation keys of the
/// deepest preset (tens of MB), far below what would exhaust memory.
pub const DEFAULT_MAX_BODY: usize = 256 << 20;

/// What both sides of a link agree on, and where this side listens and
/// connects.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkConfig {
    /// The cloud's name, one key-expression chunk (`flatcrypt/<cloud>/…`).
    pub cloud: String,
    /// Zenoh endpoints to listen on (the cloud, a router): `tcp/HOST:PORT`,
    /// or `tls/HOST:PORT` with [`LinkConfig::tls`].
    pub listen: Vec<String>,
    /// Zenoh endpoints to connect to (a plant to its cloud or router, a
    /// cloud to its router).
    pub connect: Vec<String>,
    /// Mutual TLS; `None` for plain TCP (loopback and tests).
    pub tls: Option<TlsFiles>,
    /// Bound on opening a link (TCP connect plus Zenoh and TLS handshakes).
    pub connect_timeout: Duration,
    /// Bound on one message body, checked on both sides.
    pub max_body: usize,
}

impl LinkConfig {
    /// Plain-TCP defaults, listening on `endpoints` (a cloud or a router).
    pub fn listen(endpoints: Vec<String>) -> LinkConfig {
        LinkConfig {
            cloud: DEFAULT_CLOUD.to_string(),
            listen: endpoints,
            connect: Vec::new(),
            tls: None,
            connect_timeout: Duration::from_secs(5),
            max_body: DEFAULT_MAX_BODY,
        }
    }

    /// Plain-TCP defaults, connecting to `endpoints` (a plant).
    pub fn connect(endpoints: Vec<String>) -> LinkConfig {
        LinkConfig {
            listen: Vec::new(),
            connect: endpoints,
            ..LinkConfig::listen(Vec::new())
        }
    }
}

/// Why a link configuration cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The cloud name is not a key-expression chunk.
    #[error(transparent)]
    CloudName(#[from] CloudNameError),
    /// No endpoint where one is needed.
    #[error("no endpoint to {0} (e.g. tcp/127.0.0.1:7447)")]
    NoEndpoint(&'static str),
    /// An endpoint's protocol is not the one this link uses.
    #[error("endpoint {endpoint:?}: expected a {expected}/ endpoint ({reason})")]
    Protocol {
        /// The endpoint.
        endpoint: String,
        /// `tcp` or `tls`.
        expected: &'static str,
        /// Why that protocol.
        reason: &'static str,
    },
    /// A TLS file is unusable.
    #[error(transparent)]
    Tls(#[from] TlsError),
    /// A timeout or bound is zero or too large.
    #[error("{what} = {value} is out of range ({range})")]
    OutOfRange {
        /// The setting.
        what: &'static str,
        /// Its value.
        value: String,
        /// What is accepted.
        range: &'static str,
    },
    /// Zenoh refused the configuration (its own message).
    #[error("zenoh configuration key {key}: {reason}")]
    Zenoh {
        /// The configuration key.
        key: &'static str,
        /// Zenoh's error.
        reason: String,
    },
}

/// What a Zenoh instance of ours is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Role {
    /// A cloud or a plant: a peer when it listens, a client when it only
    /// connects.
    Peer {
        /// Transports (links to other nodes) admitted at once.
        max_transports: usize,
    },
    /// A router between plants and clouds.
    Router,
}

fn millis(what: &'static str, d: Duration) -> Result<u64, ConfigError> {
    let ms = d.as_millis();
    if ms == 0 || ms > u32::MAX as u128 {
        return Err(ConfigError::OutOfRange {
            what,
            value: format!("{d:?}"),
            range: "1 ms to 49 days",
        });
    }
    Ok(ms as u64)
}

impl LinkConfig {
    /// Check everything that can be checked without opening a socket.
    pub fn check(&self) -> Result<(), ConfigError> {
        check_cloud_name(&self.cloud)?;
        if self.listen.is_empty() && self.connect.is_empty() {
            return Err(ConfigError::NoEndpoint("listen on or connect to"));
        }
        let (expected, reason) = match self.tls {
            Some(_) => (
                "tls",
                "TLS files are given, so the link must be authenticated",
            ),
            None => (
                "tcp",
                "no TLS files are given; add --tls-cert/--tls-key/--tls-ca for tls/",
            ),
        };
        for endpoint in self.listen.iter().chain(&self.connect) {
            if !endpoint.starts_with(&format!("{expected}/")) {
                return Err(ConfigError::Protocol {
                    endpoint: endpoint.clone(),
                    expected,
                    reason,
                });
            }
        }
        if let Some(tls) = &self.tls {
            tls.check()?;
        }
        millis("connect_timeout", self.connect_timeout)?;
        if self.max_body == 0 || self.max_body > u32::MAX as usize {
            return Err(ConfigError::OutOfRange {
                what: "max_body",
                value: self.max_body.to_string(),
                range: "1 byte to 4 GiB",
            });
        }
        Ok(())
    }

    /// The Zenoh configuration; `block_timeout` bounds how long a sender
    /// waits on a full queue before Zenoh drops the link.
    pub(super) fn zenoh(
        &self,
        role: Role,
        block_timeout: Duration,
    ) -> Result<zenoh::Config, ConfigError> {
        self.check()?;
        let connect_ms = millis("connect_timeout", self.connect_timeout)?;
        let block_us = millis("request timeout", block_timeout)? * 1000;
        // A side that only connects (a plant; a cloud behind a router) is a
        // Zenoh client: it attaches to one peer or router and re-attaches
        // when that link drops.
        let (mode, max_transports) = match role {
            Role::Router => ("router", 1000),
            Role::Peer { .. } if self.listen.is_empty() => ("client", 4),
            Role::Peer { max_transports } => ("peer", max_transports),
        };
        let protocol = if self.tls.is_some() { "tls" } else { "tcp" };
        // One message is header + body + Zenoh's own framing (key expression,
        // ids): 64 KiB of slack is ample for the latter.
        let max_message = HEADER_BYTES + self.max_body + (64 << 10);
        let mut settings: Vec<(&'static str, serde_json::Value)> = vec![
            ("mode", mode.into()),
            ("listen/endpoints", self.listen.clone().into()),
            ("listen/timeout_ms", 0.into()),
            ("listen/exit_on_failure", true.into()),
            ("connect/endpoints", self.connect.clone().into()),
            ("connect/timeout_ms", connect_ms.into()),
            ("connect/exit_on_failure", true.into()),
            // Zenoh re-opens a lost link to a configured endpoint by itself,
            // with this backoff.
            (
                "connect/retry",
                serde_json::json!({"period_init_ms": 50, "period_max_ms": 1000, "period_increase_factor": 2}),
            ),
            ("scouting/multicast/enabled", false.into()),
            ("scouting/gossip/enabled", false.into()),
            ("transport/unicast/open_timeout", connect_ms.into()),
            ("transport/unicast/accept_timeout", connect_ms.into()),
            ("transport/unicast/max_sessions", max_transports.into()),
            ("transport/unicast/max_links", 1.into()),
            ("transport/link/protocols", serde_json::json!([protocol])),
            ("transport/link/rx/max_message_size", max_message.into()),
            // Room for a whole sample's fragments in the send queue (16
            // batches of 64 KiB, Zenoh's maximum; 2 by default): with the
            // default, a TLS link under load dropped now and then while a
            // 300 kB message waited for batches.
            ("transport/link/tx/queue/size/data", 16.into()),
            (
                "transport/link/tx/queue/congestion_control/block/wait_before_close",
                block_us.into(),
            ),
        ];
        if let Some(tls) = &self.tls {
            settings.push(("transport/link/tls", tls.zenoh_section()));
        }
        let mut config = zenoh::Config::default();
        for (key, value) in settings {
            config
                .insert_json5(key, &value.to_string())
                .map_err(|e| ConfigError::Zenoh {
                    key,
                    reason: e.to_string(),
                })?;
        }
        Ok(config)
    }
}

/// The cloud's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ServerConfig {
    /// The link: endpoints to listen on, or a router to connect to.
    pub link: LinkConfig,
    /// Worker threads serving requests (`--threads`).
    pub threads: usize,
    /// A session without a request for this long is freed (its plant
    /// vanished without closing it).
    pub idle_timeout: Duration,
    /// Sessions held at once; a setup beyond it is refused with
    /// [`ErrorCode::Busy`](super::message::ErrorCode::Busy).
    pub max_sessions: usize,
    /// Queued requests waiting for a worker; Zenoh holds further ones back.
    pub queue: usize,
}

impl ServerConfig {
    /// Defaults: one worker per core, 30 s idle timeout, 64 sessions.
    pub fn new(link: LinkConfig) -> ServerConfig {
        ServerConfig {
            link,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            idle_timeout: Duration::from_secs(30),
            max_sessions: 64,
            queue: 256,
        }
    }

    /// Check the settings (and the link's).
    pub fn check(&self) -> Result<(), ConfigError> {
        self.link.check()?;
        millis("idle_timeout", self.idle_timeout)?;
        for (what, value) in [
            ("threads", self.threads),
            ("max_sessions", self.max_sessions),
            ("queue", self.queue),
        ] {
            if value == 0 || value > 1 << 20 {
                return Err(ConfigError::OutOfRange {
                    what,
                    value: value.to_string(),
                    range: "1 to 2^20",
                });
            }
        }
        Ok(())
    }
}

/// A plant's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ClientConfig {
    /// The link: the cloud's or a router's endpoints to connect to.
    pub link: LinkConfig,
    /// Bound on one step's round trip (the deadline logic of a real-time
    /// plant sits above it, with its own, shorter budget).
    pub request_timeout: Duration,
    /// Bound on a setup (evaluation keys are tens of MB).
    pub setup_timeout: Duration,
}

impl ClientConfig {
    /// Defaults: 5 s per step, 60 s per setup.
    pub fn new(link: LinkConfig) -> ClientConfig {
        ClientConfig {
            link,
            request_timeout: Duration::from_secs(5),
            setup_timeout: Duration::from_secs(60),
        }
    }

    /// Check the settings (and the link's).
    pub fn check(&self) -> Result<(), ConfigError> {
        self.link.check()?;
        if self.link.connect.is_empty() {
            return Err(ConfigError::NoEndpoint("connect to"));
        }
        millis("request_timeout", self.request_timeout)?;
        millis("setup_timeout", self.setup_timeout)?;
        Ok(())
    }
}
