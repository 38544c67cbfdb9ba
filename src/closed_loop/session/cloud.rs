//! The cloud's side of a session: built from the plant's setup message, it
//! holds the public plan, an evaluator with the evaluation keys and the
//! gains (as ciphertexts unless the plan made them public) — no secret key
//! — and answers each sample by running the layout's cloud half.

use super::SessionError;
use super::messages::{Kind, Message};
use crate::ckks::{EvaluationKeys, Evaluator, Params, SeededCiphertext, cloud_held};
use crate::closed_loop::layout::{Layout, LayoutGains};
use crate::closed_loop::plan::PublicPlan;
use crate::closed_loop::{LoopError, PublicGains};
use crate::control::{Chains, CloudGains, Secret, StepGains};
use crate::flat::FlatSystem;
use crate::flat::systems::{SystemVisitor, visit};
use crate::scalar::{Cipher, Fault, Scalar, cipher_reply_bytes};
use std::sync::Arc;

enum Gains {
    Clear(LayoutGains<f64>),
    Secret(LayoutGains<Secret<Cipher>>),
}

/// One plant's session on the cloud.
pub struct CloudSession<Sys> {
    system: Sys,
    public: PublicPlan,
    fingerprint: u64,
    params: Params,
    evaluator: Arc<Evaluator>,
    layout: Layout,
    gains: Gains,
    next_seq: u64,
}

/// The gains as the cloud holds them: public, or ciphertexts.
impl crate::ckks::public::sealed::Sealed for Gains {}
impl crate::ckks::CloudHeld for Gains {}

/// Compile-time: every field of a cloud session is material the cloud may
/// hold ([`CloudHeld`](crate::ckks::CloudHeld)), the system being public
/// structure. A field added without that fails the build here (the pattern
/// names every field).
fn holds_cloud_material_only<Sys: FlatSystem>(s: &CloudSession<Sys>) {
    fn structure<S: FlatSystem>(_: &S) {}
    let CloudSession {
        system,
        public,
        fingerprint,
        params,
        evaluator,
        layout,
        gains,
        next_seq,
    } = s;
    structure(system);
    cloud_held(public);
    cloud_held(fingerprint);
    cloud_held(params);
    cloud_held(evaluator);
    cloud_held(layout);
    cloud_held(gains);
    cloud_held(next_seq);
}

/// A session the cloud serves, whatever its system: cloud material only.
pub trait Served: Send + crate::ckks::CloudHeld {
    /// The answer to one sample message (or the reason it is refused; the
    /// session goes on either way).
    fn step(&mut self, msg: &Message) -> Result<Message, SessionError>;
    /// The public plan's fingerprint.
    fn fingerprint(&self) -> u64;
    /// The system the plan names.
    fn system(&self) -> &str;
}

fn expect(msg: &Message, kind: Kind) -> Result<(), SessionError> {
    if msg.kind != kind {
        return Err(SessionError::UnexpectedKind {
            expected: kind,
            got: msg.kind,
        });
    }
    Ok(())
}

fn count(what: &'static str, expected: usize, got: usize) -> Result<(), SessionError> {
    if expected != got {
        return Err(SessionError::Count {
            what,
            expected,
            got,
        });
    }
    Ok(())
}

/// The gain structure the cloud expects (entry values are positions).
fn gain_template(public: &PublicPlan, layout: Layout) -> Result<LayoutGains<()>, LoopError> {
    let orders = match layout {
        Layout::Regions { .. } => return Ok(LayoutGains::Map(())),
        Layout::PerValue => public.orders.clone(),
        Layout::Packed { order, .. } => vec![order],
    };
    let horner = public.integrator.order().saturating_sub(1);
    Ok(LayoutGains::Step(CloudGains {
        chains: Chains::new(&orders)?,
        per_chain: orders
            .iter()
            .map(|&g| StepGains {
                step: public.period,
                k: vec![(); g],
                t_k: vec![(); g],
                t_l: vec![(); g],
                horner_l: vec![vec![(); g]; horner],
            })
            .collect(),
    }))
}

/// Public gains back into step gains of every chain.
fn clear_gains(public: &PublicPlan, g: &PublicGains) -> Result<CloudGains<f64>, SessionError> {
    let bad = || LoopError::PlanMismatch {
        what: "public gains do not fit the chains",
    };
    let horner = public.integrator.order().saturating_sub(1);
    count(
        "public gains (chains)",
        public.orders.len(),
        g.per_chain.len(),
    )?;
    let per_chain = g
        .per_chain
        .iter()
        .zip(&public.orders)
        .map(|(rows, &order)| {
            if rows.len() != 3 + horner || rows.iter().any(|r| r.len() != order) {
                return Err(bad());
            }
            Ok(StepGains {
                step: public.period,
                k: rows[0].clone(),
                t_k: rows[1].clone(),
                t_l: rows[2].clone(),
                horner_l: rows[3..].to_vec(),
            })
        })
        .collect::<Result<_, _>>()?;
    Ok(CloudGains {
        chains: Chains::new(&public.orders).map_err(LoopError::from)?,
        per_chain,
    })
}

impl<Sys: FlatSystem> CloudSession<Sys> {
    /// Opens a session from the plant's setup message; returns it with the
    /// `Ready` answer.
    pub fn open(system: Sys, setup: &Message) -> Result<(Self, Message), SessionError> {
        expect(setup, Kind::Setup)?;
        let [plan, keys, gain_blobs @ ..] = setup.blobs.as_slice() else {
            return Err(SessionError::Count {
                what: "setup parts",
                expected: 2,
                got: setup.blobs.len(),
            });
        };
        let public: PublicPlan = serde_json::from_slice(plan)?;
        let fingerprint = public.fingerprint();
        if setup.fingerprint != fingerprint {
            return Err(SessionError::Fingerprint {
                expected: fingerprint,
                got: setup.fingerprint,
            });
        }
        let info = system.info();
        if info.name != public.system
            || info.orders != public.orders.as_slice()
            || info.cloud_outputs.len() != public.cloud_outputs
        {
            return Err(LoopError::PlanMismatch {
                what: "the system's structure",
            }
            .into());
        }
        let params = public.params()?;
        let evaluator =
            Arc::new(EvaluationKeys::from_bytes(&params, keys)?.into_evaluator(&params)?);
        let layout = public.layout.check(&public.orders, public.cloud_outputs)?;
        let gains = match &public.clear_gains {
            Some(g) => {
                count("encrypted gains", 0, gain_blobs.len())?;
                Gains::Clear(layout.clear_gains(&clear_gains(&public, g)?)?)
            }
            None => {
                let template = gain_template(&public, layout)?;
                count("encrypted gains", template.values(), gain_blobs.len())?;
                let mut values = gain_blobs
                    .iter()
                    .map(|b| expand(&params, &evaluator, b))
                    .collect::<Result<Vec<_>, _>>()?
                    .into_iter();
                let missing = || Cipher::from_fault(Fault::new("gain", "missing"));
                Gains::Secret(template.map(|_| Secret(values.next().unwrap_or_else(missing))))
            }
        };
        let ready = Message {
            kind: Kind::Ready,
            fingerprint,
            seq: 0,
            blobs: Vec::new(),
        };
        let session = CloudSession {
            system,
            public,
            fingerprint,
            params,
            evaluator,
            layout,
            gains,
            next_seq: 0,
        };
        holds_cloud_material_only(&session);
        Ok((session, ready))
    }

    /// Values per uplink field: z_ref, v_ref, z_hat, y, features.
    fn answer(&mut self, msg: &Message) -> Result<Message, SessionError> {
        expect(msg, Kind::Sample)?;
        if msg.fingerprint != self.fingerprint {
            return Err(SessionError::Fingerprint {
                expected: self.fingerprint,
                got: msg.fingerprint,
            });
        }
        // A replayed or reordered sample is refused; a skipped one (the
        // plant gave up on it at its deadline) is not.
        if msg.seq < self.next_seq {
            return Err(SessionError::Sequence {
                expected: self.next_seq,
                got: msg.seq,
            });
        }
        let (reference, sample) = self
            .layout
            .uplink_values(&self.public.orders, self.system.info().features.len());
        count("sample values", reference + sample, msg.blobs.len())?;
        let values = msg
            .blobs
            .iter()
            .map(|b| expand(&self.params, &self.evaluator, b))
            .collect::<Result<Vec<_>, _>>()?;
        let (reference, sample) = values.split_at(reference);
        let down = match &self.gains {
            Gains::Clear(g) => self.layout.cloud(&self.system, g, reference, sample),
            Gains::Secret(g) => self.layout.cloud(&self.system, g, reference, sample),
        }
        .map_err(|e| match e {
            crate::closed_loop::cloud::CloudError::Control(c) => LoopError::Control(c),
            crate::closed_loop::cloud::CloudError::Flat(f) => LoopError::Setup(f),
        })?;
        let blobs = self.reply_blobs(&down)?;
        self.next_seq = msg.seq + 1;
        Ok(Message {
            kind: Kind::Reply,
            fingerprint: self.fingerprint,
            seq: msg.seq,
            blobs,
        })
    }

    /// Every returned value dropped to the lowest level that holds it (the
    /// plan's downlink bound), in wire form.
    fn reply_blobs(&self, reply: &[Cipher]) -> Result<Vec<Vec<u8>>, SessionError> {
        reply
            .iter()
            .map(|v| {
                Ok(cipher_reply_bytes(
                    &self.evaluator,
                    &self.params,
                    v,
                    self.public.downlink_bits,
                    self.public.reply_trim,
                )?)
            })
            .collect()
    }
}

/// Checked field by field in `holds_cloud_material_only`.
impl<Sys: FlatSystem> crate::ckks::public::sealed::Sealed for CloudSession<Sys> {}
impl<Sys: FlatSystem> crate::ckks::CloudHeld for CloudSession<Sys> {}

impl<Sys: FlatSystem + Send> Served for CloudSession<Sys> {
    fn step(&mut self, msg: &Message) -> Result<Message, SessionError> {
        self.answer(msg)
    }
    fn fingerprint(&self) -> u64 {
        self.fingerprint
    }
    fn system(&self) -> &str {
        &self.public.system
    }
}

/// A seeded ciphertext from the wire, expanded and bound to the evaluator.
fn expand(
    params: &Params,
    evaluator: &Arc<Evaluator>,
    bytes: &[u8],
) -> Result<Cipher, SessionError> {
    let ct = SeededCiphertext::from_bytes(params, bytes)?.expand(params)?;
    Ok(Cipher::new(evaluator.clone(), ct))
}

/// Opens a session for the built-in system the setup's public plan names.
pub fn open_builtin(setup: &Message) -> Result<(Box<dyn Served>, Message), SessionError> {
    let plan = setup.blobs.first().ok_or(SessionError::Count {
        what: "setup parts",
        expected: 2,
        got: 0,
    })?;
    let public: PublicPlan = serde_json::from_slice(plan)?;
    struct Open<'a>(&'a Message);
    impl SystemVisitor for Open<'_> {
        type Output = Result<(Box<dyn Served>, Message), SessionError>;
        fn visit<Sys: FlatSystem + Clone + Send + Sync + 'static>(
            self,
            system: &Sys,
        ) -> Self::Output {
            let (session, ready) = CloudSession::open(system.clone(), self.0)?;
            Ok((Box::new(session), ready))
        }
    }
    visit(&public.system, Open(setup)).map_err(|_| SessionError::UnknownSystem(public.system))?
}
