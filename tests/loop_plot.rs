//! Figures from synthetic data: files are written, text is really rendered.

use flatcrypt::closed_loop::output::figures::{axis_label, unwrap};
use flatcrypt::closed_loop::output::plot::{
    Panel, PlotError, Role, Series, errors_figure, inputs_figure, path_figure, states_figure,
};
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("flatcrypt-loop-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A converging circle-tracking run, shaped like the paper's Figure 2.
fn synthetic() -> (Vec<Panel>, Vec<Series>) {
    let ts: Vec<f64> = (0..=600).map(|k| k as f64 * 0.025).collect();
    let reference = [
        |t: f64| t.sin(),
        |t: f64| t.cos(),
        |t: f64| t + std::f64::consts::FRAC_PI_2,
    ];
    let start = [0.5, 3.5, std::f64::consts::FRAC_PI_6];
    let names = ["x [m]", "y [m]", "θ [rad]"];
    let mut panels = Vec::new();
    let mut runs = vec![Vec::new(); 4];
    for i in 0..3 {
        let curve = |wobble: f64| -> Vec<(f64, f64)> {
            ts.iter()
                .map(|&t| {
                    let r = reference[i](t);
                    let r0 = reference[i](0.0);
                    (
                        t,
                        r + (start[i] - r0) * (-t).exp() * (1.0 + t) + wobble * (7.0 * t).sin(),
                    )
                })
                .collect()
        };
        let series = vec![
            Series {
                label: "reference".into(),
                role: Role::Reference,
                points: ts.iter().map(|&t| (t, reference[i](t))).collect(),
            },
            Series {
                label: "clear".into(),
                role: Role::Clear,
                points: curve(0.0),
            },
            Series {
                label: "quantized".into(),
                role: Role::Quantized,
                points: curve(0.02),
            },
            Series {
                label: "encrypted".into(),
                role: Role::Encrypted,
                points: curve(0.005),
            },
        ];
        if i < 2 {
            for (run, s) in runs.iter_mut().zip(&series) {
                run.push(s.points.iter().map(|p| p.1).collect::<Vec<_>>());
            }
        }
        panels.push(Panel {
            y_label: names[i].into(),
            series,
        });
    }
    let path = runs
        .iter()
        .zip(&panels[0].series)
        .map(|(xy, s)| Series {
            label: s.label.clone(),
            role: s.role,
            points: xy[0].iter().copied().zip(xy[1].iter().copied()).collect(),
        })
        .collect();
    (panels, path)
}

#[test]
fn states_and_path_figures_are_written_with_text() {
    let dir = scratch("plot");
    let (mut panels, path) = synthetic();
    // Non-finite samples (a diverged run) are skipped, not fatal.
    panels[0].series[3].points.push((15.1, f64::NAN));
    let files = states_figure(&dir, "Unicycle tracking the unit circle", "t [s]", &panels).unwrap();
    assert_eq!(files, vec![dir.join("states.png"), dir.join("states.svg")]);
    let png = std::fs::read(dir.join("states.png")).unwrap();
    assert!(png.len() > 10_000, "{} bytes", png.len());
    assert_eq!(&png[1..4], b"PNG");
    let svg = std::fs::read_to_string(dir.join("states.svg")).unwrap();
    for text in [
        "t [s]",
        "θ [rad]",
        "Unicycle tracking the unit circle",
        "encrypted",
        "quantized",
    ] {
        assert!(svg.contains(text), "SVG lacks {text:?}");
    }

    let p = path_figure(&dir, "Path in the plane", ("x [m]", "y [m]"), &path).unwrap();
    let png = std::fs::read(p).unwrap();
    assert!(png.len() > 10_000);
}

/// |mode − clear| of the synthetic panels: what the errors figure shows.
fn deviations(panels: &[Panel]) -> Vec<Panel> {
    panels
        .iter()
        .map(|p| {
            let clear = &p.series[1].points;
            Panel {
                y_label: format!("|Δ{}|", p.y_label),
                series: p.series[2..]
                    .iter()
                    .map(|s| Series {
                        label: format!("|{} − clear|", s.label),
                        role: s.role,
                        points: s
                            .points
                            .iter()
                            .zip(clear)
                            .map(|(a, b)| (a.0, (a.1 - b.1).abs()))
                            .collect(),
                    })
                    .collect(),
            }
        })
        .collect()
}

#[test]
fn errors_figure_draws_log_scale_deviations_and_both_bounds() {
    let dir = scratch("plot-errors");
    let (panels, _) = synthetic();
    let errors = deviations(&panels);
    // The first sample of every deviation is exactly 0: no room on a log
    // axis, so it is left out rather than failing.
    assert_eq!(errors[0].series[0].points[0].1, 0.0);
    let files = errors_figure(
        &dir,
        "deviation from the clear loop",
        "t [s]",
        &errors,
        Some(4.4e-7),
        Some(2.5e-4),
    )
    .unwrap();
    assert_eq!(files, vec![dir.join("errors.png"), dir.join("errors.svg")]);
    let svg = std::fs::read_to_string(dir.join("errors.svg")).unwrap();
    for text in [
        "predicted bound",
        "certified radius",
        "|encrypted − clear|",
        "|quantized − clear|",
        "1e-4",
    ] {
        assert!(svg.contains(text), "SVG lacks {text:?}");
    }
    // Without bounds the legend names none.
    errors_figure(&dir, "no bounds", "t [s]", &errors, None, None).unwrap();
    let svg = std::fs::read_to_string(dir.join("errors.svg")).unwrap();
    assert!(!svg.contains("predicted bound") && !svg.contains("certified radius"));
}

#[test]
fn inputs_figure_is_written() {
    let dir = scratch("plot-inputs");
    let (panels, _) = synthetic();
    let inputs: Vec<Panel> = panels[..2]
        .iter()
        .zip(["a [m/s²]", "ω [rad/s]"])
        .map(|(p, label)| Panel {
            y_label: label.into(),
            series: p.series[1..].to_vec(),
        })
        .collect();
    let files = inputs_figure(&dir, "applied inputs", "t [s]", &inputs).unwrap();
    assert_eq!(files, vec![dir.join("inputs.png"), dir.join("inputs.svg")]);
    let svg = std::fs::read_to_string(dir.join("inputs.svg")).unwrap();
    assert!(svg.contains("ω [rad/s]") && svg.contains("a [m/s²]"));
}

#[test]
fn angles_unwrap_and_units_follow_the_system() {
    let tau = std::f64::consts::TAU;
    // atan2 of a heading turning steadily: a 2π jump every turn.
    let wrapped: Vec<(f64, f64)> = (0..400)
        .map(|k| {
            let t = k as f64 * 0.05;
            let theta = 1.3 * t;
            (t, theta.sin().atan2(theta.cos()))
        })
        .collect();
    let unwrapped = unwrap(wrapped.clone());
    for (k, p) in unwrapped.iter().enumerate() {
        assert!(
            (p.1 - 1.3 * k as f64 * 0.05).abs() < 1e-9,
            "sample {k}: {}",
            p.1
        );
    }
    assert!(
        wrapped
            .windows(2)
            .any(|w| (w[1].1 - w[0].1).abs() > 0.9 * tau)
    );
    assert_eq!(axis_label("unicycle", "x"), "x [m]");
    assert_eq!(axis_label("unicycle", "theta"), "θ [rad]");
    assert_eq!(axis_label("unicycle", "omega"), "ω [rad/s]");
    assert_eq!(axis_label("double-integrator", "px"), "px");
    assert_eq!(axis_label("pvtol", "theta"), "θ [rad]");
}

#[test]
fn empty_input_is_an_error_and_empty_series_draw() {
    let dir = scratch("plot-empty");
    assert!(matches!(
        states_figure(&dir, "t", "t", &[]),
        Err(PlotError::Empty)
    ));
    let panel = Panel {
        y_label: "x".into(),
        series: vec![],
    };
    states_figure(&dir, "nothing", "t", &[panel]).unwrap();
    path_figure(&dir, "nothing", ("x", "y"), &[]).unwrap();
    assert!(matches!(
        errors_figure(&dir, "t", "t", &[], Some(1e-7), None),
        Err(PlotError::Empty)
    ));
}

#[test]
fn unwritable_directory_is_an_error() {
    let dir = scratch("plot-bad").join("missing");
    let panel = Panel {
        y_label: "x".into(),
        series: vec![],
    };
    assert!(matches!(
        states_figure(&dir, "x", "t", &[panel]),
        Err(PlotError::Draw { .. })
    ));
}
