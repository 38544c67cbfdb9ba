//! The plant: continuous dynamics integrated between samples by the adaptive
//! Dormand–Prince solver, with the input held (zero-order hold).

use super::ode::{Tolerances, integrate};
use crate::flat::{FlatError, FlatSystem};

/// A flat system's physical state and its solver settings.
pub struct Plant<'a, Sys> {
    system: &'a Sys,
    state: Vec<f64>,
    tolerances: Tolerances,
}

impl<'a, Sys: FlatSystem> Plant<'a, Sys> {
    /// The plant at `state`.
    pub fn new(system: &'a Sys, state: Vec<f64>) -> Self {
        Plant {
            system,
            state,
            tolerances: Tolerances::default(),
        }
    }

    /// The current state: what the loop records and measures, and what the
    /// next sample advances from.
    pub fn state(&self) -> &[f64] {
        &self.state
    }

    /// What the plant measures: the flat outputs.
    pub fn measure(&self) -> Result<Vec<f64>, FlatError> {
        self.system.flat_outputs(&self.state)
    }

    /// Advances over [t0, t1] with `u` held. On failure the state is the
    /// last one the solver accepted.
    pub fn advance(&mut self, u: &[f64], t0: f64, t1: f64) -> Result<(), PlantError> {
        let mut failure = None;
        let system = self.system;
        let result = integrate(
            |_, x, dx| match system.dynamics(x, u) {
                Ok(f) => dx.copy_from_slice(&f),
                Err(e) => {
                    failure.get_or_insert(e);
                    dx.fill(f64::NAN);
                }
            },
            t0,
            t1,
            &mut self.state,
            &self.tolerances,
        );
        if let Some(e) = failure {
            return Err(PlantError::Flat(e));
        }
        let stats = result.map_err(PlantError::Ode)?;
        self.tolerances.initial_step = stats.next_step.or(self.tolerances.initial_step);
        Ok(())
    }
}

/// Why the plant could not advance.
#[derive(Debug)]
pub enum PlantError {
    /// The dynamics refused the state or input.
    Flat(FlatError),
    /// The solver failed.
    Ode(super::ode::OdeError),
}
