//! The figures of a run, drawn from its recording.

use super::plot::{Panel, Role, Series, path_figure, states_figure};
use super::record::Recording;
use crate::closed_loop::LoopError;
use crate::flat::FlatSystem;
use std::path::{Path, PathBuf};

/// Figure 2 (three state panels) and the path of the flat outputs.
pub fn write<Sys: FlatSystem>(
    system: &Sys,
    rec: &Recording,
    out: &Path,
) -> Result<Vec<PathBuf>, LoopError> {
    let info = system.info();
    let shown: Vec<&str> = info
        .states
        .iter()
        .filter(|s| !info.extension.contains(s))
        .take(3)
        .copied()
        .collect();
    let role = |mode: &str| match mode {
        "encrypted" => Role::Encrypted,
        "quantized" => Role::Quantized,
        _ => Role::Clear,
    };
    let modes = rec.modes();
    let mut panels = Vec::new();
    for s in &shown {
        let mut reference = rec.series("clear", &format!("{s}_ref"))?;
        if *s == "theta" {
            // The reference heading comes from atan2 in (−π, π]; draw it on
            // the branch of the plant's (continuous) heading.
            let plant = rec.series("clear", s)?;
            reference = same_branch(reference, &plant);
        }
        let mut series = vec![Series {
            label: "reference".into(),
            role: Role::Reference,
            points: reference,
        }];
        for m in &modes {
            series.push(Series {
                label: m.to_string(),
                role: role(m),
                points: rec.series(m, s)?,
            });
        }
        panels.push(Panel {
            y_label: if *s == "theta" {
                "θ [rad]".into()
            } else {
                s.to_string()
            },
            series,
        });
    }
    let title = format!("{}: states against time", info.name);
    let mut files = states_figure(out, &title, "t [s]", &panels)?;
    let path_of = |mode: &str, reference: bool| -> Vec<(f64, f64)> {
        rec.mode_rows(mode)
            .filter_map(|r| {
                system
                    .flat_outputs(if reference { &r.reference } else { &r.state })
                    .ok()
            })
            .filter(|z| z.len() >= 2)
            .map(|z| (z[0], z[1]))
            .collect()
    };
    let mut path = vec![Series {
        label: "reference".into(),
        role: Role::Reference,
        points: path_of("clear", true),
    }];
    for m in &modes {
        path.push(Series {
            label: m.to_string(),
            role: role(m),
            points: path_of(m, false),
        });
    }
    files.push(path_figure(
        out,
        &format!("{}: flat outputs", info.name),
        &path,
    )?);
    Ok(files)
}

/// Each angle of `points` moved by a multiple of 2π to lie within π of
/// the matching angle of `like`.
fn same_branch(mut points: Vec<(f64, f64)>, like: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let tau = std::f64::consts::TAU;
    for (p, l) in points.iter_mut().zip(like) {
        p.1 += tau * ((l.1 - p.1) / tau).round();
    }
    points
}
