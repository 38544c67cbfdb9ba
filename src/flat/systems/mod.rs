//! The built-in flat systems and a registry the CLI lists and dispatches on.

mod car;
mod double_integrator;
mod pvtol;
mod unicycle;

pub use car::KinematicCar;
pub use double_integrator::DoubleIntegrator;
pub use pvtol::Pvtol;
pub use unicycle::Unicycle;

use super::{FlatError, FlatSystem, SystemInfo};

/// Code to run with a built-in system chosen at run time (generic over the
/// system type, so the cloud polynomial stays generic over the scalar).
pub trait SystemVisitor {
    /// What the visit returns.
    type Output;
    /// Called with the chosen system (default parameters).
    fn visit<Sys: FlatSystem + Clone + Send + Sync + 'static>(self, system: &Sys) -> Self::Output;
}

/// The one list of built-in systems, by position.
fn dispatch<V: SystemVisitor>(index: usize, visitor: V) -> Option<V::Output> {
    Some(match index {
        0 => visitor.visit(&Unicycle::default()),
        1 => visitor.visit(&DoubleIntegrator::default()),
        2 => visitor.visit(&KinematicCar::default()),
        3 => visitor.visit(&Pvtol::default()),
        _ => return None,
    })
}

struct Info;
impl SystemVisitor for Info {
    type Output = SystemInfo;
    fn visit<Sys: FlatSystem + Clone + Send + Sync + 'static>(self, system: &Sys) -> SystemInfo {
        system.info()
    }
}

/// Names and sizes of every built-in system.
pub fn all() -> Vec<SystemInfo> {
    (0..).map_while(|i| dispatch(i, Info)).collect()
}

/// Runs `visitor` on the built-in system called `name`.
pub fn visit<V: SystemVisitor>(name: &str, visitor: V) -> Result<V::Output, FlatError> {
    let systems = all();
    let unknown = || FlatError::UnknownSystem {
        name: name.to_string(),
        known: systems
            .iter()
            .map(|s| s.name)
            .collect::<Vec<_>>()
            .join(", "),
    };
    let index = systems
        .iter()
        .position(|s| s.name == name)
        .ok_or_else(unknown)?;
    dispatch(index, visitor).ok_or_else(unknown)
}

/// The description of the built-in system called `name`.
pub fn by_name(name: &str) -> Result<SystemInfo, FlatError> {
    visit(name, Info)
}

/// Every built-in system, for `flatcrypt systems`.
pub fn describe_all() -> String {
    all()
        .iter()
        .map(SystemInfo::describe)
        .collect::<Vec<_>>()
        .join("\n")
}
