//! The figures of a run, drawn from its recording: `states` (Figure 2),
//! `inputs`, `errors` (each mode against the clear loop, with the bounds of
//! the report) and `path`.

use super::plot::{Panel, Role, Series, errors_figure, inputs_figure, path_figure, states_figure};
use super::record::{Recording, Row, group_values};
use super::report::{ErrorBound, Report};
use crate::closed_loop::LoopError;
use crate::closed_loop::output::record::Group;
use crate::flat::FlatSystem;
use std::path::{Path, PathBuf};

/// Every figure of a run into `out`; the bounds drawn on the errors figure
/// come from `report` (the predicted error bound and the certificate's
/// state radius, each when present).
pub fn write<Sys: FlatSystem>(
    system: &Sys,
    rec: &Recording,
    report: &Report,
    out: &Path,
) -> Result<Vec<PathBuf>, LoopError> {
    if rec.is_fleet() {
        // Robot 0's figures as for one robot, then the fleet's own.
        let mut files = write(system, &rec.only_robot(0), report, out)?;
        files.extend(fleet(system, rec, out)?);
        return Ok(files);
    }
    let info = system.info();
    let name = info.name;
    let modes = rec.modes();
    let label = |column: &str| axis_label(name, column);

    // States: the non-extension states (the paper shows x, y, θ).
    let shown: Vec<&str> = info
        .states
        .iter()
        .filter(|s| !info.extension.contains(s))
        .take(3)
        .copied()
        .collect();
    let mut panels = Vec::new();
    for s in &shown {
        let angle = is_angle(name, s);
        let mut reference = rec.series("clear", &format!("{s}_ref"))?;
        if angle {
            // The reference heading comes from atan2 in (−π, π]: unwrap it,
            // then put it on the branch of the plant's heading at the end of
            // the run, so a heading that converges modulo 2π (a robot that
            // turned the other way) is drawn converging.
            reference = unwrap(reference);
            if let Some(last) = unwrap(rec.series("clear", s)?).last() {
                reference = same_branch(reference, *last);
            }
        }
        let mut series = vec![Series {
            label: "reference".into(),
            role: Role::Reference,
            points: reference,
        }];
        for m in &modes {
            let points = rec.series(m, s)?;
            series.push(Series {
                label: m.to_string(),
                role: role(m),
                points: if angle { unwrap(points) } else { points },
            });
        }
        panels.push(Panel {
            y_label: label(s),
            series,
        });
    }
    let mut files = states_figure(out, &format!("{name}: states"), "t [s]", &panels)?;

    // Inputs the plant applied, every mode.
    let inputs: Vec<Panel> = rec
        .input_names()
        .iter()
        .map(|u| -> Result<Panel, LoopError> {
            let series = modes
                .iter()
                .map(|m| {
                    Ok(Series {
                        label: m.to_string(),
                        role: role(m),
                        points: rec.series(m, u)?,
                    })
                })
                .collect::<Result<_, LoopError>>()?;
            Ok(Panel {
                y_label: label(u),
                series,
            })
        })
        .collect::<Result<_, _>>()?;
    if !inputs.is_empty() {
        files.extend(inputs_figure(
            out,
            &format!("{name}: applied inputs"),
            "t [s]",
            &inputs,
        )?);
    }

    // Deviations from the clear loop, every state.
    let others: Vec<&str> = modes.iter().copied().filter(|m| *m != "clear").collect();
    if !others.is_empty() {
        let clear: Vec<&Row> = rec.mode_rows("clear").collect();
        let errors: Vec<Panel> = rec
            .state_names()
            .iter()
            .enumerate()
            .map(|(i, s)| Panel {
                y_label: deviation_label(&label(s)),
                series: others
                    .iter()
                    .map(|m| Series {
                        label: format!("|{m} − clear|"),
                        role: role(m),
                        points: deviation(rec, m, &clear, i, is_angle(name, s)),
                    })
                    .collect(),
            })
            .collect();
        let predicted = report.predicted_error_bound.as_ref().map(|b| match b {
            ErrorBound::Uniform(v) => *v,
            ErrorBound::PerColumn(m) => m.values().copied().fold(0.0, f64::max),
        });
        let radius = report
            .certificate
            .as_ref()
            .and_then(|c| c.get("radius_state"))
            .and_then(serde_json::Value::as_f64);
        files.extend(errors_figure(
            out,
            &format!("{name}: deviation from the clear loop"),
            "t [s]",
            &errors,
            predicted,
            radius,
        )?);
    }

    // The flat outputs in the plane.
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
    let (zx, zy) = plane_labels(name);
    files.push(path_figure(
        out,
        &format!("{name}: path of the flat outputs"),
        (&zx, &zy),
        &path,
    )?);
    Ok(files)
}

/// A fleet's figures: `fleet_paths` (the recorded robots' paths, the
/// clear loop's reference and the encrypted loop, or clear without it) and
/// `fleet_errors` (every robot's final tracking error against its quantile,
/// per mode).
fn fleet<Sys: FlatSystem>(
    system: &Sys,
    rec: &Recording,
    out: &Path,
) -> Result<Vec<PathBuf>, LoopError> {
    let name = system.info().name;
    let modes = rec.modes();
    let shown = if modes.contains(&"encrypted") {
        "encrypted"
    } else {
        "clear"
    };
    let robots: std::collections::BTreeSet<usize> = rec.rows().iter().map(|r| r.robot).collect();
    let plane = |r: &Row, reference: bool| {
        system
            .flat_outputs(if reference { &r.reference } else { &r.state })
            .ok()
            .filter(|z| z.len() >= 2)
            .map(|z| (z[0], z[1]))
    };
    let mut series = Vec::new();
    for &robot in &robots {
        let rows = || rec.mode_rows(shown).filter(move |r| r.robot == robot);
        series.push(Series {
            label: if series.is_empty() {
                "reference".into()
            } else {
                String::new()
            },
            role: Role::Reference,
            points: rows().filter_map(|r| plane(r, true)).collect(),
        });
        series.push(Series {
            label: if series.len() == 1 {
                shown.to_string()
            } else {
                String::new()
            },
            role: role(shown),
            points: rows().filter_map(|r| plane(r, false)).collect(),
        });
    }
    let (zx, zy) = plane_labels(name);
    let mut files = vec![super::plot::named_path_figure(
        out,
        "fleet_paths",
        &format!(
            "{name}: {} recorded robots of the fleet ({shown})",
            robots.len()
        ),
        (&zx, &zy),
        &series,
    )?];
    let n = rec.state_names().len();
    let mut panel = Panel {
        y_label: "final ‖h(x) − h(x_ref)‖".into(),
        series: Vec::new(),
    };
    if let Some(trace) = rec.trace() {
        for m in &modes {
            let mut e: Vec<f64> = trace
                .robots
                .iter()
                .filter(|((mode, _), _)| mode == m)
                .filter_map(|(_, t)| {
                    let z = system.flat_outputs(t.last_state(n)).ok()?;
                    let r = system.flat_outputs(&t.last_reference).ok()?;
                    Some(
                        z.iter()
                            .zip(&r)
                            .map(|(a, b)| (a - b).powi(2))
                            .sum::<f64>()
                            .sqrt(),
                    )
                })
                .collect();
            e.sort_by(f64::total_cmp);
            let count = e.len().max(1) as f64;
            panel.series.push(Series {
                label: m.to_string(),
                role: role(m),
                points: e
                    .into_iter()
                    .enumerate()
                    .map(|(i, x)| ((i as f64 + 0.5) / count, x))
                    .collect(),
            });
        }
    }
    files.extend(super::plot::distribution_figure(
        out,
        "fleet_errors",
        &format!("{name}: final tracking error over the fleet"),
        "quantile over the robots",
        &[panel],
    )?);
    Ok(files)
}

fn role(mode: &str) -> Role {
    match mode {
        "encrypted" => Role::Encrypted,
        "quantized" => Role::Quantized,
        _ => Role::Clear,
    }
}

/// |mode − clear| of state `i`, sample by sample at equal times (a run that
/// stopped early compares only what it recorded); angles modulo 2π.
fn deviation(
    rec: &Recording,
    mode: &str,
    clear: &[&Row],
    i: usize,
    angle: bool,
) -> Vec<(f64, f64)> {
    rec.mode_rows(mode)
        .zip(clear)
        .filter(|(a, b)| a.t == b.t)
        .map(|(a, b)| {
            let d = group_values(a, Group::State)[i] - group_values(b, Group::State)[i];
            let d = if angle {
                d - std::f64::consts::TAU * (d / std::f64::consts::TAU).round()
            } else {
                d
            };
            (a.t, d.abs())
        })
        .collect()
}

/// Axis label of a recorded column: its symbol and unit where the system's
/// physical meaning is known, the plain column name otherwise.
pub fn axis_label(system: &str, column: &str) -> String {
    let metric = matches!(system, "unicycle" | "kinematic-car");
    let known = match (column, metric) {
        ("x", true) => "x [m]",
        ("y", true) => "y [m]",
        ("v", true) => "v [m/s]",
        ("a", true) => "a [m/s²]",
        ("omega", true) => "ω [rad/s]",
        ("delta", true) => "δ [rad]",
        ("theta", _) => "θ [rad]",
        _ => return column.replace("theta", "θ"),
    };
    known.into()
}

/// `"|Δx| [m]"` from `"x [m]"`.
fn deviation_label(label: &str) -> String {
    match label.split_once(" [") {
        Some((symbol, unit)) => format!("|Δ{symbol}| [{unit}"),
        None => format!("|Δ{label}|"),
    }
}

/// Whether a column is an angle (drawn unwrapped, compared modulo 2π).
fn is_angle(system: &str, column: &str) -> bool {
    column == "theta" || (system == "kinematic-car" && column == "delta")
}

/// Axis labels of the path figure (the first two flat outputs).
fn plane_labels(system: &str) -> (String, String) {
    match system {
        "double-integrator" => ("px".into(), "py".into()),
        _ => (axis_label(system, "x"), axis_label(system, "y")),
    }
}

/// Remove the 2π jumps of an angle sampled finely enough that true changes
/// between samples stay below π.
pub fn unwrap(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let tau = std::f64::consts::TAU;
    let mut offset = 0.0;
    let mut last: Option<f64> = None;
    for p in points.iter_mut().filter(|p| p.1.is_finite()) {
        if let Some(prev) = last {
            offset -= tau * ((p.1 - prev) / tau).round();
        }
        last = Some(p.1);
        p.1 += offset;
    }
    points
}

/// The whole curve moved by the multiple of 2π that brings it within π of
/// `like` = (t, θ) at the sample nearest to t.
fn same_branch(mut points: Vec<(f64, f64)>, like: (f64, f64)) -> Vec<(f64, f64)> {
    let tau = std::f64::consts::TAU;
    let nearest = points
        .iter()
        .filter(|p| p.1.is_finite())
        .min_by(|a, b| (a.0 - like.0).abs().total_cmp(&(b.0 - like.0).abs()));
    if let Some(&(_, theta)) = nearest {
        let shift = tau * ((like.1 - theta) / tau).round();
        points.iter_mut().for_each(|p| p.1 += shift);
    }
    points
}
