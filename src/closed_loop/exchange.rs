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
    pub gains: &'a CloudGains<G>,
    /// Sees every answer.
    pub inspect: F,
    /// The coming sample's z_ref and v_ref, encoded.
    reference: Option<[Vec<D::Value>; 2]>,
}

impl<'a, Sys, D: Domain, G, F> Local<'a, Sys, D, G, F> {
    /// A local cloud for one run.
    pub fn new(
        system: &'a Sys,
        layout: Layout,
        domain: &'a mut D,
        gains: &'a CloudGains<G>,
        inspect: F,
    ) -> Self {
        Local {
            system,
            layout,
            domain,
            gains,
            inspect,
            reference: None,
        }
    }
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
        let down = self.layout.cloud(self.system, self.gains, &up)?;
        (self.inspect)(&down);
        Ok(Downlink {
            z_hat: decode_all(self.domain, &down.z_hat)?,
            input: decode_all(self.domain, &down.input)?,
        })
    }
}
