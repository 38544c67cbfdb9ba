//! The plant's side of a session: an [`Exchange`] that encrypts the
//! layout's lanes with the plant's keys, sends them to a remote cloud over a
//! [`CloudLink`] and decrypts the answer. It checks that every answer is the
//! reply to the sample it sent (kind, plan fingerprint, sequence number)
//! before decrypting anything. A sample with no reply in time is a miss
//! (the loop applies its fallback input); a session the cloud lost is
//! opened again under fresh keys, with backoff, while the loop goes on.

use super::messages::{Kind, Message};
use super::{CloudLink, SessionError};
use crate::closed_loop::exchange::{Answer, Exchange};
use crate::closed_loop::layout::{ExchangeError, Lanes, LayoutGains, SampleLanes};
use crate::closed_loop::output::latency::Histogram;
use crate::closed_loop::plan::Plan;
use crate::flat::FlatSystem;
use crate::scalar::{Domain, Encrypted, Traffic};
use std::time::{Duration, Instant};

/// Fault counts of a remote session, for `report.json` → `network`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RemoteCounters {
    /// Sessions opened again after the cloud lost one (restart, timeout).
    pub reconnects: u64,
    /// Samples with no reply in time (late, or no cloud reachable).
    pub missed: u64,
    /// Setups attempted while the cloud was unreachable, that failed.
    pub failed_setups: u64,
}

/// First wait before setting up again after a lost session; doubled on
/// each failure up to [`RESUME_MAX`].
pub const RESUME_INITIAL: Duration = Duration::from_millis(50);
/// Longest wait between setup attempts.
pub const RESUME_MAX: Duration = Duration::from_secs(1);

/// A remote cloud, as the plant's loop sees it.
pub struct Remote<'a, L> {
    plant: &'a mut Encrypted,
    link: L,
    fingerprint: u64,
    /// The public plan as sent at setup.
    public: Vec<u8>,
    /// The gains' lanes, when they travel encrypted.
    gain_lanes: Option<LayoutGains<Vec<f64>>>,
    replies: usize,
    seq: u64,
    reference: Vec<Vec<u8>>,
    /// The session is gone on the cloud; the next attempt not before this.
    lost: Option<Instant>,
    backoff: Duration,
    /// Fresh keys are in place for the next setup attempt.
    rekeyed: bool,
    restarted: bool,
    log: fn(&str),
    /// Setup bytes sent (public plan, evaluation keys, gains), every setup.
    pub setup_bytes: usize,
    /// Round trip of every answered sample: from the request sent to the
    /// reply read.
    pub round_trips: Histogram,
    /// Faults survived.
    pub counters: RemoteCounters,
}

impl<'a, L: CloudLink> Remote<'a, L> {
    /// Opens a session on the cloud at the other end of `link`: sends the
    /// public part of `plan`, the evaluation keys and the gains (encrypted
    /// unless the plan makes them public), and waits for the cloud's `Ready`.
    /// `log` gets one line per fault survived later (a missed sample, a
    /// lost session, a reconnect).
    pub fn open<Sys: FlatSystem>(
        system: &Sys,
        plan: &Plan,
        plant: &'a mut Encrypted,
        link: L,
        log: fn(&str),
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
            lost: None,
            backoff: RESUME_INITIAL,
            rekeyed: false,
            restarted: false,
            log,
            setup_bytes: 0,
            round_trips: Histogram::new(),
            counters: RemoteCounters::default(),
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
        let ready = self.link.open(self.fingerprint, &setup)?;
        answer(&ready, Kind::Ready, self.fingerprint, 0)?;
        self.setup_bytes += setup.len();
        self.seq = 0;
        Ok(())
    }

    /// After a lost session: a new one under fresh keys (the old keys'
    /// evaluation keys may sit on a cloud that is gone), once the backoff
    /// has passed. Returns whether the session is open.
    fn resume(&mut self) -> Result<bool, SessionError> {
        let Some(due) = self.lost else {
            return Ok(true);
        };
        if Instant::now() < due {
            return Ok(false);
        }
        if !self.rekeyed {
            self.plant.rekey()?;
            self.rekeyed = true;
        }
        match self.setup() {
            Ok(()) => {
                self.lost = None;
                self.rekeyed = false;
                self.backoff = RESUME_INITIAL;
                self.restarted = true;
                self.counters.reconnects += 1;
                (self.log)("session opened again under fresh keys; the observer restarts");
                Ok(true)
            }
            Err(e) if e.is_miss() || e.is_lost() => {
                self.counters.failed_setups += 1;
                self.lost = Some(Instant::now() + self.backoff);
                self.backoff = (self.backoff * 2).min(RESUME_MAX);
                Ok(false)
            }
            Err(e) => Err(e),
        }
    }

    /// A fault that leaves the sample without a reply: counted, logged, and
    /// the session marked lost when the cloud no longer knows it.
    fn missed(&mut self, e: &SessionError) -> Answer {
        self.counters.missed += 1;
        if e.is_lost() && self.lost.is_none() {
            (self.log)(&format!("session lost ({e}); opening a new one"));
            self.lost = Some(Instant::now());
        } else if self.counters.missed.is_power_of_two() {
            (self.log)(&format!(
                "sample {} missed ({e}); {} missed so far",
                self.seq, self.counters.missed
            ));
        }
        Answer::Missed
    }

    /// Tells the cloud the plant leaves, so it frees the session now rather
    /// than at its idle timeout.
    pub fn close(mut self) -> Result<(), SessionError> {
        if self.lost.is_some() {
            return Ok(());
        }
        let bye = Message {
            kind: Kind::Close,
            fingerprint: self.fingerprint,
            seq: self.seq,
            blobs: Vec::new(),
        };
        self.link.close(&bye.to_bytes())
    }
}

/// The cloud's answer, which must be a `kind` of this session and sample;
/// a refusal is returned as the cloud's reason.
fn answer(bytes: &[u8], kind: Kind, fingerprint: u64, seq: u64) -> Result<Message, SessionError> {
    let msg = Message::from_bytes(bytes)?;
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

impl<L: CloudLink> Exchange for Remote<'_, L> {
    fn traffic(&self) -> Traffic {
        self.plant.traffic()
    }

    fn reference(&mut self, lanes: &Lanes) -> Result<(), ExchangeError> {
        if !self.resume().map_err(session)? {
            return Ok(());
        }
        if self.plant.renew_keys(self.replies as u64)? {
            self.setup().map_err(session)?;
        }
        self.reference = lanes
            .iter()
            .map(|l| self.plant.seal(l))
            .collect::<Result<_, _>>()?;
        Ok(())
    }

    fn sample(
        &mut self,
        lanes: &SampleLanes,
        within: Option<Duration>,
    ) -> Result<Answer, ExchangeError> {
        if self.lost.is_some() {
            self.counters.missed += 1;
            return Ok(Answer::Missed);
        }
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
        let sent = Instant::now();
        let seq = self.seq;
        // Every attempt uses up its number: a late reply the cloud did
        // compute must not be mistaken for the next one's.
        self.seq += 1;
        let reply = match self.link.request(&msg.to_bytes(), within) {
            Ok(bytes) => answer(&bytes, Kind::Reply, self.fingerprint, seq).map_err(session)?,
            Err(e) if e.is_miss() || e.is_lost() => return Ok(self.missed(&e)),
            Err(e) => return Err(session(e)),
        };
        self.round_trips.record(sent.elapsed());
        if reply.blobs.len() != self.replies {
            return Err(session(SessionError::Count {
                what: "reply values",
                expected: self.replies,
                got: reply.blobs.len(),
            }));
        }
        Ok(Answer::Reply(
            reply
                .blobs
                .iter()
                .map(|b| self.plant.open(b))
                .collect::<Result<Vec<_>, _>>()?,
        ))
    }

    fn restarted(&mut self) -> bool {
        std::mem::take(&mut self.restarted)
    }
}
