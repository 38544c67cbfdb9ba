//! Figures from synthetic data: files are written, text is really rendered.

use flatcrypt::closed_loop::output::plot::{
    Panel, PlotError, Role, Series, path_figure, states_figure,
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
    let names = ["x", "y", "θ [rad]"];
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

    let p = path_figure(&dir, "Path in the plane", &path).unwrap();
    let png = std::fs::read(p).unwrap();
    assert!(png.len() > 10_000);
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
    path_figure(&dir, "nothing", &[]).unwrap();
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
