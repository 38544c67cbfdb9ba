//! The plant's side of a session: an [`Exchange`] that encrypts the
//! layout's lanes with the plant's keys, sends them to a remote cloud over a
//! [`Transport`] and decrypts the answer. It checks that every answer is the
//! reply to the sample it sent (kind, plan fingerprint, sequence number)
//! before decrypting anything.

use super::SessionError;
use super::messages::{Kind, Message};
use crate::closed_loop::exchange::Exchange;
use crate::closed_loop::layout::{ExchangeError, Lanes, LayoutGains, SampleLanes};
use crate::closed_loop::plan::Plan;
use crate::closed_loop::transport::Transport;
use crate::flat::FlatSystem;
use crate::scalar::{Domain, Encrypted, Traffic};

/// A remote cloud, as the plant's loop sees it.
pub struct Remote<'a, T> {
    plant: &'a mut Encrypted,
    link: T,
    fingerprint: u64,
    /// The public plan as sent at setup.
    public: Vec<u8>,
    /// The gains' lanes, when they travel encrypted.
    gain_lanes: Option<LayoutGains<Vec<f64>>>,
    replies: usize,
    seq: u64,
    reference: Vec<Vec<u8>>,
    /// Setup bytes sent (public plan, evaluation keys, gains), every setup.
    pub setup_bytes: usize,
    /// Round trip of every sample: from the request sent to the reply read.
    pub round_trips: Vec<std::time::Duration>,
}

impl<'a, T: Transport> Remote<'a, T> {
    /// Opens a session on the cloud at the other end of `link`: sends the
    /// public part of `plan`, the evaluation keys and the gains (encrypted
    /// unless the plan makes them public), and waits for the cloud's `Ready`.
    pub fn open<Sys: FlatSystem>(
        system: &Sys,
        plan: &Plan,
        plant: &'a mut Encrypted,
        link: T,
    ) -> Result<Self, SessionError> {
        let info = system.info();
        let layout = plan.layout_for(plant.lanes())?;
        let mut public = plan.public(system);
        public.downlink_bits = plant.downlink_bits();
        let gain_lanes = match public.clear_gains {
            None => Some(layout.gain_lanes(&plan.step_gains)?),
            Some(_) => None,
        };
        let mut remote = Remote {
            plant,
            link,
            fingerprint: public.fingerprint(),
            public: serde_json::to_vec(&public)?,
            gain_lanes,
            replies: layout.reply_values(info.orders.iter().sum(), info.cloud_outputs.len()),
            seq: 0,
            reference: Vec::new(),
            setup_bytes: 0,
            round_trips: Vec::new(),
        };
        remote.setup()?;
        Ok(remote)
    }

    /// Sends the setup under the plant's current keys and waits for
    /// `Ready`; the cloud's session starts over at sample 0.
    fn setup(&mut self) -> Result<(), SessionError> {
        let mut blobs = vec![
            self.public.clone(),
            self.plant
                .cloud()
                .evaluation_keys()
                .to_bytes(self.plant.params()),
        ];
        if let Some(lanes) = &self.gain_lanes {
            let mut failed = None;
            lanes.map(|l| match self.plant.seal(l) {
                Ok(b) => blobs.push(b),
                Err(e) => {
                    failed.get_or_insert(e);
                }
            });
            if let Some(e) = failed {
                return Err(e.into());
            }
        }
        let setup = Message {
            kind: Kind::Setup,
            fingerprint: self.fingerprint,
            seq: 0,
            blobs,
        }
        .to_bytes();
        self.link.send(&setup)?;
        answer(&mut self.link, Kind::Ready, self.fingerprint, 0)?;
        self.setup_bytes += setup.len();
        self.seq = 0;
        Ok(())
    }

    /// Tells the cloud the plant leaves, so it frees the session now rather
    /// than at its idle timeout.
    pub fn close(mut self) -> Result<(), SessionError> {
        let bye = Message {
            kind: Kind::Close,
            fingerprint: self.fingerprint,
            seq: self.seq,
            blobs: Vec::new(),
        };
        self.link.send(&bye.to_bytes())?;
        Ok(())
    }
}

/// The next message on `link`, which must be a `kind` of this session and
/// sample; a refusal is returned as the cloud's reason.
fn answer<T: Transport>(
    link: &mut T,
    kind: Kind,
    fingerprint: u64,
    seq: u64,
) -> Result<Message, SessionError> {
    let msg = Message::from_bytes(&link.recv()?)?;
    if msg.kind == Kind::Refused {
        let why = msg
            .blobs
            .first()
            .map(|b| String::from_utf8_lossy(b).into_owned());
        return Err(SessionError::Refused(why.unwrap_or_default()));
    }
    if msg.kind != kind {
        return Err(SessionError::UnexpectedKind {
            expected: kind,
            got: msg.kind,
        });
    }
    if msg.fingerprint != fingerprint {
        return Err(SessionError::Fingerprint {
            expected: fingerprint,
            got: msg.fingerprint,
        });
    }
    if msg.seq != seq {
        return Err(SessionError::Sequence {
            expected: seq,
            got: msg.seq,
        });
    }
    Ok(msg)
}

fn session(e: SessionError) -> ExchangeError {
    ExchangeError::Session(Box::new(e))
}

impl<T: Transport> Exchange for Remote<'_, T> {
    fn traffic(&self) -> Traffic {
        self.plant.traffic()
    }

    fn reference(&mut self, lanes: &Lanes) -> Result<(), ExchangeError> {
        if self.plant.renew_keys(self.replies as u64)? {
            self.setup().map_err(session)?;
        }
        self.reference = lanes
            .iter()
            .map(|l| self.plant.seal(l))
            .collect::<Result<_, _>>()?;
        Ok(())
    }

    fn sample(&mut self, lanes: &SampleLanes) -> Result<Lanes, ExchangeError> {
        let mut blobs = std::mem::take(&mut self.reference);
        for l in &lanes.values {
            blobs.push(self.plant.seal(l)?);
        }
        let msg = Message {
            kind: Kind::Sample,
            fingerprint: self.fingerprint,
            seq: self.seq,
            blobs,
        };
        let sent = std::time::Instant::now();
        self.link
            .send(&msg.to_bytes())
            .map_err(|e| session(e.into()))?;
        let reply =
            answer(&mut self.link, Kind::Reply, self.fingerprint, self.seq).map_err(session)?;
        self.round_trips.push(sent.elapsed());
        self.seq += 1;
        if reply.blobs.len() != self.replies {
            return Err(session(SessionError::Count {
                what: "reply values",
                expected: self.replies,
                got: reply.blobs.len(),
            }));
        }
        Ok(reply
            .blobs
            .iter()
            .map(|b| self.plant.open(b))
            .collect::<Result<Vec<_>, _>>()?)
    }
}
