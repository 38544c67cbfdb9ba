//! One sample's round trip through the cloud, as the plant sees it: the
//! layout's lanes go out, the decoded reply comes back. The loop is written
//! against [`Exchange`]; [`Local`] encodes with a `Domain` and runs the
//! cloud's half of the layout in the same process, a network session sends
//! the encrypted lanes to a remote cloud running the same half.

use super::layout::{ExchangeError, Lanes, Layout, LayoutGains, SampleLanes};
use crate::control::Gain;
use crate::flat::FlatSystem;
use crate::scalar::{Domain, DomainError, Traffic};
use std::time::Duration;

/// The plant's view of the cloud for one run.
pub trait Exchange {
    /// Bytes that crossed the boundary so far.
    fn traffic(&self) -> Traffic;
    /// Takes the lanes of the coming sample's reference values (known in
    /// advance, so they are encoded before the sample's clock starts; none
    /// when the layout carries the reference in the sample's value), after
    /// renewing the keys if the sample's decryptions would exceed their
    /// budget.
    fn reference(&mut self, lanes: &Lanes) -> Result<(), ExchangeError>;
    /// Sends a sample's values and returns the reply's values, decoded, or
    /// [`Answer::Missed`] if no reply came within `within` (`None`: the
    /// link's own timeout) — a network cloud late or unreachable; an
    /// in-process cloud always answers.
    fn sample(
        &mut self,
        lanes: &SampleLanes,
        within: Option<Duration>,
    ) -> Result<Answer, ExchangeError>;
    /// Whether the cloud's session was opened anew (under fresh keys, after
    /// it was lost) since the last call: the cloud then knows nothing of
    /// the past, and the loop restarts its observer from the measurements.
    fn restarted(&mut self) -> bool {
        false
    }
}

/// The cloud's answer to one sample, as the loop sees it.
#[derive(Debug, Clone, PartialEq)]
pub enum Answer {
    /// The reply's values, decoded.
    Reply(Lanes),
    /// No reply in time: the sample did not happen (the plant applies its
    /// fallback input and keeps its estimate).
    Missed,
}

/// Encodes gain lanes into gains of a domain (again, after new keys).
pub type EncodeGains<D, G> =
    fn(&mut D, &LayoutGains<Vec<f64>>) -> Result<LayoutGains<G>, DomainError>;

/// Gain lanes and how to encode them.
pub struct Renew<D, G> {
    lanes: LayoutGains<Vec<f64>>,
    encode: EncodeGains<D, G>,
}

/// The cloud in the same process: values of a `Domain`, the layout's cloud
/// circuit called directly, every answer shown to `inspect` before it is
/// decoded (the `Bound` dry run reads its error bounds there).
pub struct Local<'a, Sys, D: Domain, G, F> {
    /// The system whose cloud polynomial runs.
    pub system: &'a Sys,
    /// Where the values sit.
    pub layout: Layout,
    /// The plant's encoder and decoder.
    pub domain: &'a mut D,
    /// The cloud's gains.
    pub gains: LayoutGains<G>,
    /// Sees every answer.
    pub inspect: F,
    /// The gains' lanes and their encoding, when the domain's keys can be
    /// renewed (the gains are then encoded again under the new keys).
    renew: Option<Renew<D, G>>,
    /// The coming sample's reference values, encoded.
    reference: Vec<D::Value>,
}

impl<'a, Sys, D: Domain, G, F> Local<'a, Sys, D, G, F> {
    /// A local cloud for one run.
    pub fn new(
        system: &'a Sys,
        layout: Layout,
        domain: &'a mut D,
        gains: LayoutGains<G>,
        inspect: F,
    ) -> Self {
        Local {
            system,
            layout,
            domain,
            gains,
            inspect,
            renew: None,
            reference: Vec::new(),
        }
    }

    /// Gains encoded from `lanes` by `encode`, encoded again whenever the
    /// domain renews its keys.
    pub fn renewing(mut self, lanes: LayoutGains<Vec<f64>>, encode: EncodeGains<D, G>) -> Self {
        self.renew = Some(Renew { lanes, encode });
        self
    }
}

/// Decryptions one sample's reply needs, for `system` under `layout`.
pub fn replies_per_sample<Sys: FlatSystem>(layout: Layout, system: &Sys) -> u64 {
    let info = system.info();
    layout.reply_values(info.orders.iter().sum(), info.cloud_outputs.len()) as u64
}

fn encode_all<D: Domain>(d: &mut D, lanes: &[Vec<f64>]) -> Result<Vec<D::Value>, DomainError> {
    lanes.iter().map(|l| d.encode(l)).collect()
}

fn decode_all<D: Domain>(d: &mut D, values: &[D::Value]) -> Result<Vec<Vec<f64>>, DomainError> {
    values.iter().map(|v| d.decode(v)).collect()
}

impl<Sys, D, G, F> Exchange for Local<'_, Sys, D, G, F>
where
    Sys: FlatSystem,
    D: Domain,
    G: Gain<D::Value>,
    F: FnMut(&[D::Value]),
{
    fn traffic(&self) -> Traffic {
        self.domain.traffic()
    }

    fn reference(&mut self, lanes: &Lanes) -> Result<(), ExchangeError> {
        // New keys, if this sample's decryptions would exceed the budget,
        // before anything of the sample is encoded.
        let upcoming = replies_per_sample(self.layout, self.system);
        if self.domain.renew_keys(upcoming)?
            && let Some(r) = &self.renew
        {
            self.gains = (r.encode)(self.domain, &r.lanes)?;
        }
        self.reference = encode_all(self.domain, lanes)?;
        Ok(())
    }

    fn sample(
        &mut self,
        lanes: &SampleLanes,
        _within: Option<Duration>,
    ) -> Result<Answer, ExchangeError> {
        let reference = std::mem::take(&mut self.reference);
        let sample = encode_all(self.domain, &lanes.values)?;
        let reply = self
            .layout
            .cloud(self.system, &self.gains, &reference, &sample)?;
        (self.inspect)(&reply);
        Ok(Answer::Reply(decode_all(self.domain, &reply)?))
    }
}
