//! One sample's round trip through the cloud, as the plant sees it: the
//! layout's lanes go out, the decoded reply comes back. The loop is written
//! against [`Exchange`]; [`Local`] encodes with a `Domain` and runs the
//! cloud's half of the layout in the same process, a network session sends
//! the encrypted lanes to a remote cloud running the same half.

use super::cloud::{Downlink, Uplink};
use super::layout::{ExchangeError, Lanes, Layout, SampleLanes};
use crate::control::{CloudGains, Gain};
use crate::flat::FlatSystem;
use crate::scalar::{Domain, DomainError, Traffic};

/// The plant's view of the cloud for one run.
pub trait Exchange {
    /// Bytes that crossed the boundary so far.
    fn traffic(&self) -> Traffic;
    /// Takes the reference of the coming sample (known in advance, so it is
    /// encoded before the sample's clock starts).
    fn reference(&mut self, z_ref: &Lanes, v_ref: &Lanes) -> Result<(), ExchangeError>;
    /// Sends a sample's values and returns the decoded reply.
    fn sample(&mut self, lanes: &SampleLanes) -> Result<Downlink<Vec<f64>>, ExchangeError>;
}

/// Encodes gain lanes into gains of a domain (again, after new keys).
pub type EncodeGains<D, G> =
    fn(&mut D, &CloudGains<Vec<f64>>) -> Result<CloudGains<G>, DomainError>;

/// Gain lanes and how to encode them.
pub struct Renew<D, G> {
    lanes: CloudGains<Vec<f64>>,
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
    pub gains: CloudGains<G>,
    /// Sees every answer.
    pub inspect: F,
    /// The gains' lanes and their encoding, when the domain's keys can be
    /// renewed (the gains are then encoded again under the new keys).
    renew: Option<Renew<D, G>>,
    /// The coming sample's z_ref and v_ref, encoded.
    reference: Option<[Vec<D::Value>; 2]>,
}

impl<'a, Sys, D: Domain, G, F> Local<'a, Sys, D, G, F> {
    /// A local cloud for one run.
    pub fn new(
        system: &'a Sys,
        layout: Layout,
        domain: &'a mut D,
        gains: CloudGains<G>,
        inspect: F,
    ) -> Self {
        Local {
            system,
            layout,
            domain,
            gains,
            inspect,
            renew: None,
            reference: None,
        }
    }

    /// Gains encoded from `lanes` by `encode`, encoded again whenever the
    /// domain renews its keys.
    pub fn renewing(mut self, lanes: CloudGains<Vec<f64>>, encode: EncodeGains<D, G>) -> Self {
        self.renew = Some(Renew { lanes, encode });
        self
    }
}

/// Decryptions one sample's reply needs: ẑ's values and the cloud outputs.
pub fn replies_per_sample(layout: Layout, z_values: usize, cloud_outputs: usize) -> u64 {
    (z_values
        + match layout {
            Layout::PerValue => cloud_outputs,
            Layout::Packed { .. } => 1,
        }) as u64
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
    F: FnMut(&Downlink<D::Value>),
{
    fn traffic(&self) -> Traffic {
        self.domain.traffic()
    }

    fn reference(&mut self, z_ref: &Lanes, v_ref: &Lanes) -> Result<(), ExchangeError> {
        // New keys, if this sample's decryptions would exceed the budget,
        // before anything of the sample is encoded.
        let outputs = self.system.info().cloud_outputs.len();
        let upcoming = replies_per_sample(self.layout, z_ref.len(), outputs);
        if self.domain.renew_keys(upcoming)?
            && let Some(r) = &self.renew
        {
            self.gains = (r.encode)(self.domain, &r.lanes)?;
        }
        self.reference = Some([
            encode_all(self.domain, z_ref)?,
            encode_all(self.domain, v_ref)?,
        ]);
        Ok(())
    }

    fn sample(&mut self, lanes: &SampleLanes) -> Result<Downlink<Vec<f64>>, ExchangeError> {
        let [z_ref, v_ref] = self.reference.take().unwrap_or_default();
        let up = Uplink {
            z_hat: encode_all(self.domain, &lanes.z_hat)?,
            y: encode_all(self.domain, &lanes.y)?,
            z_ref,
            v_ref,
            features: encode_all(self.domain, &lanes.features)?,
        };
        let down = self.layout.cloud(self.system, &self.gains, &up)?;
        (self.inspect)(&down);
        Ok(Downlink {
            z_hat: decode_all(self.domain, &down.z_hat)?,
            input: decode_all(self.domain, &down.input)?,
        })
    }
}
