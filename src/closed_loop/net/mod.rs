//! The plant–cloud link over a real network, on Zenoh.
//!
//! The cloud is a [`Server`] that answers Zenoh queries under
//! `flatcrypt/<cloud>/` ([`keys`]); each plant is a [`Client`] that opens a
//! session with one setup request and then sends one request per sample.
//! Query/reply rather than publish/subscribe: a sample is a request with
//! exactly one answer, and a query carries its own timeout and reply
//! routing (measured on loopback by `benches/net.rs`: see
//! `docs/deployment.md`).
//!
//! Messages are framed and versioned ([`message`]); the server keeps a
//! session table, serves many sessions on a worker pool, refuses and counts
//! whatever does not decode, and frees a session on close or idle timeout.
//! What a setup or a step computes is a [`CloudService`] plugged in by the
//! caller. The link can be mutually authenticated with TLS ([`tls`]), and
//! cloud and plants on different machines can meet at a [`Router`].

pub mod client;
pub mod config;
pub mod keys;
pub mod message;
pub mod router;
pub mod server;
mod sessions;
pub mod tls;

use std::time::Duration;

pub use client::{Client, ClientCounters, Reply};
pub use config::{ClientConfig, ConfigError, LinkConfig, ServerConfig};
pub use message::{DecodeError, ErrorCode, Header, Kind};
pub use router::Router;
pub use server::{CloudService, Rejections, Server, ServerEvent, ServerStats};
pub use tls::{TlsError, TlsFiles};

/// Why a network operation failed.
#[derive(Debug, thiserror::Error)]
pub enum NetError {
    /// The settings are unusable.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Zenoh failed (opening the session, declaring, querying).
    #[error("zenoh {op}: {reason}")]
    Zenoh {
        /// What was attempted.
        op: &'static str,
        /// Zenoh's message.
        reason: String,
    },
    /// A worker thread could not be started.
    #[error("starting a worker thread: {0}")]
    Thread(std::io::Error),
    /// No reply within the timeout.
    #[error("no reply on {key} within {after:?}")]
    Timeout {
        /// The key expression queried.
        key: String,
        /// The timeout.
        after: Duration,
    },
    /// The query ended at once without a reply: no cloud of that name is
    /// reachable now (link down, or the cloud is not running).
    #[error("no cloud answers on {key}")]
    NoCloud {
        /// The key expression queried.
        key: String,
    },
    /// The cloud refused the request.
    #[error("cloud refused the request ({code:?}): {reason}")]
    Rejected {
        /// Why, in one word.
        code: ErrorCode,
        /// Why, in the cloud's words.
        reason: String,
    },
    /// The reply does not decode.
    #[error("undecodable reply: {0}")]
    BadReply(DecodeError),
    /// The reply decodes but answers another request.
    #[error("reply {got:?} does not answer request {sent:?}")]
    ReplyMismatch {
        /// The request's header.
        sent: Header,
        /// The reply's header.
        got: Header,
    },
    /// The body to send exceeds the bound.
    #[error("cannot send: {0}")]
    Encode(DecodeError),
    /// A step or close without an open session.
    #[error("no open session (call setup first)")]
    NoSession,
}

impl NetError {
    pub(crate) fn zenoh<E: std::fmt::Display>(op: &'static str) -> impl FnOnce(E) -> NetError {
        move |e| NetError::Zenoh {
            op,
            reason: e.to_string(),
        }
    }

    /// The session is gone on the cloud's side (restart, idle timeout):
    /// open a new one with fresh keys.
    pub fn is_session_lost(&self) -> bool {
        matches!(
            self,
            NetError::Rejected {
                code: ErrorCode::UnknownSession,
                ..
            }
        )
    }

    /// Worth retrying later with the same session (no reply, no cloud yet).
    pub fn is_transient(&self) -> bool {
        matches!(self, NetError::Timeout { .. } | NetError::NoCloud { .. })
    }
}
