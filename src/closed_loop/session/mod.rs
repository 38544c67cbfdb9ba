//! Plant and cloud as two parties of a session over a [`Transport`]: the
//! plant opens it with the public part of its plan, the evaluation keys and
//! the encrypted gains, then sends each sample's encrypted values and reads
//! the answer. The cloud holds evaluation keys only (a [`CloudSession`] has
//! no secret key in it) and runs the layout's cloud half on what it
//! receives; every message carries the plan's fingerprint and a sequence
//! number, and whatever does not decode or does not belong is refused with
//! a reason, never a crash.
//!
//! [`Transport`]: super::transport::Transport

mod cloud;
mod link;
pub mod messages;
mod plant;
mod serve;
#[cfg(feature = "net")]
mod service;

pub use cloud::{CloudSession, Served, open_builtin};
pub use link::{CloudLink, Framed};
pub use plant::{Remote, RemoteCounters};
pub use serve::{SessionSummary, serve};
#[cfg(feature = "net")]
pub use service::BuiltinCloud;

use super::error::LoopError;
use super::transport::TransportError;
use crate::ckks::{CkksError, WireError};
use crate::scalar::DomainError;

/// Why a session message was refused or a session could not go on.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// Not a session message.
    #[error("not a flatcrypt session message (bad magic)")]
    BadMagic,
    /// A message kind this protocol does not have.
    #[error("unknown message kind {0}")]
    UnknownKind(u8),
    /// A message of another kind than the protocol expects here.
    #[error("expected a {expected:?} message, got {got:?}")]
    UnexpectedKind {
        /// What the protocol expects.
        expected: messages::Kind,
        /// What arrived.
        got: messages::Kind,
    },
    /// The message ends inside a field.
    #[error("message truncated in its {what}")]
    Truncated {
        /// The field.
        what: &'static str,
    },
    /// Bytes after the last blob.
    #[error("{0} bytes after the message")]
    Trailing(usize),
    /// More blobs than any message carries.
    #[error("{count} blobs (at most {max})")]
    TooManyBlobs {
        /// Announced.
        count: usize,
        /// Limit.
        max: usize,
    },
    /// A message of another session (or of a plan computed otherwise).
    #[error("plan fingerprint {got:016x}, this session's is {expected:016x}")]
    Fingerprint {
        /// This session's.
        expected: u64,
        /// The message's.
        got: u64,
    },
    /// A replayed or reordered sample (or, on the plant, a reply to
    /// another sample than the one it waits for).
    #[error("sample number {got}, expected at least {expected} (replayed or out of order)")]
    Sequence {
        /// The next sample number.
        expected: u64,
        /// The message's.
        got: u64,
    },
    /// A message with the wrong number of values for the plan's layout.
    #[error("{what}: {got} values, the plan's layout has {expected}")]
    Count {
        /// Which part.
        what: &'static str,
        /// The layout's.
        expected: usize,
        /// The message's.
        got: usize,
    },
    /// The public plan does not parse.
    #[error("public plan: {0}")]
    Plan(#[from] serde_json::Error),
    /// The public plan does not fit the system or the parameters.
    #[error("public plan: {0}")]
    PlanMismatch(Box<LoopError>),
    /// The system named by the plan is not one this cloud serves.
    #[error("system {0:?} is not served here")]
    UnknownSystem(String),
    /// A ciphertext or key that does not decode for the plan's parameters.
    #[error(transparent)]
    Wire(#[from] WireError),
    /// The cloud's evaluation failed (a value carried a fault).
    #[error(transparent)]
    Ckks(#[from] CkksError),
    /// The plant could not encrypt or decrypt.
    #[error(transparent)]
    Domain(#[from] DomainError),
    /// The link failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The cloud refused a message of the plant's, with its reason.
    #[error("the cloud refused: {0}")]
    Refused(String),
    /// The network link failed, timed out or was refused.
    #[cfg(feature = "net")]
    #[error(transparent)]
    Net(#[from] crate::closed_loop::net::NetError),
}

impl SessionError {
    /// No answer this time (none within the wait, or no cloud reachable
    /// now): the plant applies its fallback input and goes on.
    pub fn is_miss(&self) -> bool {
        match self {
            #[cfg(feature = "net")]
            SessionError::Net(e) => e.is_transient(),
            _ => false,
        }
    }

    /// The cloud no longer knows the session (it restarted, or freed it):
    /// the plant opens a new one, under fresh keys.
    pub fn is_lost(&self) -> bool {
        match self {
            #[cfg(feature = "net")]
            SessionError::Net(e) => {
                e.is_session_lost() || matches!(e, crate::closed_loop::net::NetError::NoSession)
            }
            _ => false,
        }
    }
}

impl From<LoopError> for SessionError {
    fn from(e: LoopError) -> Self {
        SessionError::PlanMismatch(Box::new(e))
    }
}
