//! The cloud's loop over one link: open a session from the first message,
//! answer samples until the plant closes it or the link fails, refuse
//! (with a reason, and a count) whatever does not belong.

use super::messages::{Kind, Message};
use super::{SessionError, open_builtin};
use crate::closed_loop::transport::{Transport, TransportError};

/// How one served session ended, for the cloud's log.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct SessionSummary {
    /// The public plan's fingerprint (0 if no session was opened).
    pub fingerprint: u64,
    /// The system it ran.
    pub system: String,
    /// Samples answered.
    pub samples: u64,
    /// Messages refused.
    pub refused: u64,
    /// The plant said goodbye (rather than vanishing or timing out).
    pub closed: bool,
    /// New setups of the same plan (the plant renewed its keys).
    pub rekeys: u64,
}

/// Serves the one session on `link`; returns when the plant closes it, the
/// link fails or times out, or the setup is refused (that refusal is sent
/// and counted). `log` gets one line per refusal.
pub fn serve<T: Transport>(mut link: T, mut log: impl FnMut(&str)) -> SessionSummary {
    let mut out = SessionSummary::default();
    let setup = match link.recv() {
        Ok(frame) => Message::from_bytes(&frame),
        Err(TransportError::Closed) => return out,
        Err(e) => {
            log(&format!("link refused: {e}"));
            out.refused += 1;
            return out;
        }
    };
    let (mut session, ready) = match setup.and_then(|m| open_builtin(&m)) {
        Ok((session, ready)) => {
            out.system = session.system().to_string();
            (session, ready)
        }
        Err(e) => {
            log(&format!("setup refused: {e}"));
            out.refused += 1;
            let _ = link.send(&Message::refused(0, 0, &e).to_bytes());
            return out;
        }
    };
    out.fingerprint = session.fingerprint();
    if link.send(&ready.to_bytes()).is_err() {
        return out;
    }
    loop {
        let frame = match link.recv() {
            Ok(frame) => frame,
            Err(TransportError::Closed) => break,
            Err(e) => {
                log(&format!("link ended: {e}"));
                break;
            }
        };
        let answer = match Message::from_bytes(&frame) {
            Ok(m) if m.kind == Kind::Close => {
                out.closed = true;
                break;
            }
            // The plant's keys were renewed: the session starts over under
            // the new evaluation keys and gains.
            Ok(m) if m.kind == Kind::Setup => match open_builtin(&m) {
                Ok((fresh, ready)) if fresh.fingerprint() == session.fingerprint() => {
                    session = fresh;
                    out.rekeys += 1;
                    ready
                }
                Ok(_) => refuse(
                    &mut out,
                    &mut log,
                    0,
                    session.fingerprint(),
                    SessionError::Fingerprint {
                        expected: session.fingerprint(),
                        got: m.fingerprint,
                    },
                ),
                Err(e) => refuse(&mut out, &mut log, 0, session.fingerprint(), e),
            },
            Ok(m) => match session.step(&m) {
                Ok(reply) => {
                    out.samples += 1;
                    reply
                }
                Err(e) => refuse(&mut out, &mut log, m.seq, session.fingerprint(), e),
            },
            Err(e) => refuse(&mut out, &mut log, 0, session.fingerprint(), e),
        };
        if link.send(&answer.to_bytes()).is_err() {
            break;
        }
    }
    out
}

fn refuse(
    out: &mut SessionSummary,
    log: &mut impl FnMut(&str),
    seq: u64,
    fingerprint: u64,
    e: SessionError,
) -> Message {
    out.refused += 1;
    log(&format!("message refused: {e}"));
    Message::refused(fingerprint, seq, &e)
}
