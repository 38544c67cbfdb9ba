//! The cloud's sessions as a [`CloudService`] of the Zenoh server: a setup
//! body is the plant's setup message and opens a [`Served`] session of the
//! built-in system its public plan names; a step body is a sample message,
//! answered by the session. The server keeps the session table, the
//! worker pool and the refusal counts; this module only computes.

use super::messages::{Kind, Message};
use super::{Served, SessionError, open_builtin};
use crate::closed_loop::net::CloudService;

/// The cloud of the `cloud` program: serves every built-in system, holding
/// for each session what its setup sent (public plan, evaluation keys,
/// encrypted gains) and nothing else.
#[derive(Debug, Default, Clone, Copy)]
pub struct BuiltinCloud;

impl CloudService for BuiltinCloud {
    type Session = Box<dyn Served>;
    type Error = SessionError;

    fn setup(
        &self,
        fingerprint: u64,
        body: &[u8],
    ) -> Result<(Self::Session, Vec<u8>), Self::Error> {
        let msg = Message::from_bytes(body)?;
        if msg.fingerprint != fingerprint {
            return Err(SessionError::Fingerprint {
                expected: fingerprint,
                got: msg.fingerprint,
            });
        }
        let (session, ready) = open_builtin(&msg)?;
        Ok((session, ready.to_bytes()))
    }

    fn step(&self, session: &mut Self::Session, body: &[u8]) -> Result<Vec<u8>, Self::Error> {
        let msg = Message::from_bytes(body)?;
        if msg.kind == Kind::Setup {
            // New keys open a new session on this link (its own setup).
            return Err(SessionError::UnexpectedKind {
                expected: Kind::Sample,
                got: Kind::Setup,
            });
        }
        Ok(session.step(&msg)?.to_bytes())
    }
}
