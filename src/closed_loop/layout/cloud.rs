//! The cloud's half of a layout: the uplink's values taken apart into the
//! circuit's inputs, one sample of observer, feedback and cloud polynomial,
//! and the reply's values — generic over the scalar, holding no secret.

use super::{Layout, LayoutGains, Outputs};
use crate::closed_loop::cloud::{CloudError, Uplink};
use crate::control::{CloudGains, ControlError, Gain};
use crate::flat::FlatSystem;
use crate::scalar::Scalar;

fn dimension(what: &'static str, expected: usize, got: usize) -> CloudError {
    CloudError::Control(ControlError::Dimension {
        what,
        expected,
        got,
    })
}

/// `values` split into consecutive runs of `sizes`, or the count error.
fn split<S: Clone>(
    what: &'static str,
    values: &[S],
    sizes: &[usize],
) -> Result<Vec<Vec<S>>, CloudError> {
    let total: usize = sizes.iter().sum();
    if values.len() != total {
        return Err(dimension(what, total, values.len()));
    }
    let mut rest = values;
    Ok(sizes
        .iter()
        .map(|&n| {
            let (head, tail) = rest.split_at(n);
            rest = tail;
            head.to_vec()
        })
        .collect())
}

impl Layout {
    /// Cloud: one sample on the uplink's values — those of the reference,
    /// encoded ahead, and the sample's own, in the order the plant's half
    /// lays them out — returning the reply's values.
    pub fn cloud<Sys: FlatSystem, S: Scalar, G: Gain<S>>(
        &self,
        system: &Sys,
        gains: &LayoutGains<G>,
        reference: &[S],
        sample: &[S],
    ) -> Result<Vec<S>, CloudError> {
        match (self.groups(), gains) {
            (Some(_), LayoutGains::Map(c)) => {
                split("reference values", reference, &[])?;
                let [x] = sample else {
                    return Err(dimension("sample values", 1, sample.len()));
                };
                Ok(vec![c.times(x).relinearized()])
            }
            (None, LayoutGains::Step(g)) => {
                let up = self.uplink(system, reference, sample)?;
                self.circuit(system, g, &up)
            }
            _ => Err(dimension("gains of the layout", 1, 0)),
        }
    }

    /// The circuit's inputs from the uplink's values (per value, packed).
    fn uplink<Sys: FlatSystem, S: Scalar>(
        &self,
        system: &Sys,
        reference: &[S],
        sample: &[S],
    ) -> Result<Uplink<S>, CloudError> {
        let info = system.info();
        let (n, p, features) = (
            info.orders.iter().sum::<usize>(),
            info.orders.len(),
            info.features.len(),
        );
        let (r, s) = match *self {
            Layout::Packed {
                order,
                outputs: Outputs::Plant,
                ..
            } => (
                split("reference values", reference, &[order, 1])?,
                split("sample values", sample, &[order, 1])?,
            ),
            Layout::Packed { order, .. } => (
                split("reference values", reference, &[order, 1])?,
                split("sample values", sample, &[order, 1, 1])?,
            ),
            _ => (
                split("reference values", reference, &[n, p])?,
                split("sample values", sample, &[n, p, features])?,
            ),
        };
        let mut r = r.into_iter();
        let mut s = s.into_iter();
        let next = |it: &mut std::vec::IntoIter<Vec<S>>| it.next().unwrap_or_default();
        Ok(Uplink {
            z_ref: next(&mut r),
            v_ref: next(&mut r),
            z_hat: next(&mut s),
            y: next(&mut s),
            features: next(&mut s),
        })
    }

    /// One sample of observer, feedback and cloud polynomial on the inputs:
    /// the reply's values (ẑ's, then the cloud outputs).
    fn circuit<Sys: FlatSystem, S: Scalar, G: Gain<S>>(
        &self,
        system: &Sys,
        gains: &CloudGains<G>,
        up: &Uplink<S>,
    ) -> Result<Vec<S>, CloudError> {
        let sample = gains
            .sample(&up.z_hat, &up.y, &up.z_ref, &up.v_ref)
            .map_err(CloudError::Control)?;
        if self.plant_outputs() {
            // The plant forms the cloud outputs from v; every value leaves
            // relinearized (a fleet's reply is most of its traffic, and a
            // relinearized reply travels trimmed).
            return Ok(sample
                .z_hat
                .iter()
                .chain(&sample.v)
                .map(Scalar::relinearized)
                .collect());
        }
        let input = match (self, up.features.first(), sample.v.first()) {
            (Layout::PerValue, _, _) => system
                .cloud_input(&up.features, &sample.v)
                .map_err(CloudError::Flat)?,
            // R ⊙ v is not multiplied again: it leaves as it is formed (for
            // ciphertexts a degree-3 tensor, no key switch on the cloud).
            (_, Some(rows), Some(v)) => vec![rows.mul_output(v)],
            _ => return Err(dimension("packed rows and flat inputs", 1, 0)),
        };
        Ok(sample.z_hat.into_iter().chain(input).collect())
    }
}
