//! The plant's end of its link to a cloud: one answer per request. A
//! session over a real network ([`net::Client`](crate::closed_loop::net::Client),
//! Zenoh queries) and one over an in-process [`Transport`] (the tests'
//! embedded cloud) look the same to [`Remote`](super::Remote).

use super::SessionError;
use crate::closed_loop::transport::Transport;
use std::time::Duration;

/// A request/answer link to one cloud.
pub trait CloudLink {
    /// Opens a session (closing any open one) with a setup message of the
    /// plan with `fingerprint`; returns the cloud's answer.
    fn open(&mut self, fingerprint: u64, setup: &[u8]) -> Result<Vec<u8>, SessionError>;
    /// One sample's request; its answer, or [`SessionError::is_miss`] if none
    /// came within `within` (a real-time plant passes what is left of its
    /// period; `None`: the link's own request timeout).
    fn request(&mut self, frame: &[u8], within: Option<Duration>) -> Result<Vec<u8>, SessionError>;
    /// Leaves the open session, so the cloud frees it now; `bye` is the
    /// session's close message.
    fn close(&mut self, bye: &[u8]) -> Result<(), SessionError>;
}

/// A [`Transport`] that carries whole frames in order, as a request/answer
/// link (the wait is the transport's own: an in-process cloud is never
/// late).
#[derive(Debug)]
pub struct Framed<T>(pub T);

impl<T: Transport> CloudLink for Framed<T> {
    fn open(&mut self, _fingerprint: u64, setup: &[u8]) -> Result<Vec<u8>, SessionError> {
        self.0.send(setup)?;
        Ok(self.0.recv()?)
    }

    fn request(
        &mut self,
        frame: &[u8],
        _within: Option<Duration>,
    ) -> Result<Vec<u8>, SessionError> {
        self.0.send(frame)?;
        Ok(self.0.recv()?)
    }

    fn close(&mut self, bye: &[u8]) -> Result<(), SessionError> {
        Ok(self.0.send(bye)?)
    }
}

#[cfg(feature = "net")]
mod zenoh_link {
    use super::{CloudLink, SessionError};
    use crate::closed_loop::net::Client;
    use std::time::Duration;

    /// Session messages travel as the bodies of the Zenoh link's requests;
    /// the link adds the session id, its own sequence number and the
    /// fingerprint in its header.
    impl CloudLink for Client {
        fn open(&mut self, fingerprint: u64, setup: &[u8]) -> Result<Vec<u8>, SessionError> {
            if self.session().is_some() {
                // Best effort: the cloud frees it at its idle timeout anyway.
                let _ = Client::close(self);
            }
            Ok(self.setup(fingerprint, setup)?.body)
        }

        fn request(
            &mut self,
            frame: &[u8],
            within: Option<Duration>,
        ) -> Result<Vec<u8>, SessionError> {
            Ok(match within {
                // A deadline already passed still gets the shortest wait
                // Zenoh takes, so the request is sent and counted.
                Some(w) => self.step_within(frame, w.max(Duration::from_millis(1)))?,
                None => self.step(frame)?,
            }
            .body)
        }

        fn close(&mut self, _bye: &[u8]) -> Result<(), SessionError> {
            Ok(Client::close(self)?)
        }
    }
}
