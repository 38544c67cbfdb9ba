//! Recording rows and writing `trajectory.csv`, including after a failed run.

use flatcrypt::closed_loop::output::record::{Group, RecordError, Recording};
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("flatcrypt-loop-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn unicycle() -> Recording {
    Recording::new(
        ["x", "y", "theta", "v"],
        ["x_ref", "y_ref", "theta_ref"],
        ["v_dot", "omega"],
    )
    .unwrap()
}

#[test]
fn header_and_rows_round_trip_as_text() {
    let mut rec = unicycle();
    rec.push(
        "clear",
        0.0,
        &[0.5, 3.5, 0.5, 1.0],
        &[0.0, 1.0, 0.0],
        &[0.1, -0.2],
    )
    .unwrap();
    rec.push(
        "encrypted",
        0.0,
        &[0.5, 3.5, 0.5, 1.0],
        &[0.0, 1.0, 0.0],
        &[0.1, f64::NAN],
    )
    .unwrap();
    let csv = rec.to_csv();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "mode,t,x,y,theta,v,x_ref,y_ref,theta_ref,v_dot,omega"
    );
    assert_eq!(lines[1], "clear,0,0.5,3.5,0.5,1,0,1,0,0.1,-0.2");
    assert_eq!(lines[2], "encrypted,0,0.5,3.5,0.5,1,0,1,0,0.1,NaN");
    // Shortest round-trip formatting: values parse back exactly.
    let x: f64 = 0.1 + 0.2;
    rec.push("clear", x, &[x; 4], &[x; 3], &[x; 2]).unwrap();
    let last = rec.to_csv().lines().last().unwrap().to_string();
    let parsed: f64 = last.split(',').nth(1).unwrap().parse().unwrap();
    assert_eq!(parsed, x);
    assert_eq!(rec.modes(), vec!["clear", "encrypted"]);
}

#[test]
fn widths_and_names_are_checked() {
    let mut rec = unicycle();
    assert!(matches!(
        rec.push("clear", 0.0, &[1.0; 3], &[0.0; 3], &[0.0; 2]),
        Err(RecordError::Width {
            group: "state",
            expected: 4,
            got: 3
        })
    ));
    assert!(matches!(
        rec.push("a,b", 0.0, &[1.0; 4], &[0.0; 3], &[0.0; 2]),
        Err(RecordError::BadName { .. })
    ));
    assert!(Recording::new(["x\n"], ["r"], ["u"]).is_err());
    assert!(rec.rows().is_empty());
    assert_eq!(rec.locate("theta_ref").unwrap(), (Group::Reference, 2));
    assert!(matches!(rec.locate("z"), Err(RecordError::Missing { .. })));
}

#[test]
fn series_extracts_one_mode() {
    let mut rec = unicycle();
    for k in 0..3 {
        let t = k as f64;
        rec.push("clear", t, &[t, 0.0, 0.0, 0.0], &[0.0; 3], &[0.0; 2])
            .unwrap();
        rec.push("encrypted", t, &[-t, 0.0, 0.0, 0.0], &[0.0; 3], &[0.0; 2])
            .unwrap();
    }
    assert_eq!(
        rec.series("encrypted", "x").unwrap(),
        vec![(0.0, 0.0), (1.0, -1.0), (2.0, -2.0)]
    );
}

#[derive(Debug, thiserror::Error)]
enum RunError {
    #[error("singular at t = {0}")]
    Singular(f64),
    #[error(transparent)]
    Record(#[from] RecordError),
}

#[test]
fn failed_run_still_writes_what_was_recorded() {
    let path = scratch("partial").join("trajectory.csv");
    let mut rec = unicycle();
    let run = |rec: &mut Recording| -> Result<(), RunError> {
        for k in 0..10 {
            let t = k as f64 * 0.1;
            if k == 4 {
                return Err(RunError::Singular(t));
            }
            rec.push("clear", t, &[t; 4], &[0.0; 3], &[0.0; 2])?;
        }
        Ok(())
    };
    let outcome = run(&mut rec);
    let result = rec.write_csv_then(&path, outcome);
    assert!(matches!(result, Err(RunError::Singular(t)) if (t - 0.4).abs() < 1e-12));
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text.lines().count(), 1 + 4, "header + 4 recorded rows");

    // A successful run whose file cannot be written reports the write error.
    let bad = scratch("partial")
        .join("no-such-dir")
        .join("trajectory.csv");
    let result: Result<(), RunError> = rec.write_csv_then(&bad, Ok(()));
    assert!(matches!(
        result,
        Err(RunError::Record(RecordError::Io { .. }))
    ));
}

/// A streaming recording writes every row as it comes and keeps at most
/// `keep` rows per mode in memory, evenly thinned, the first row always.
#[test]
fn a_streaming_recording_writes_every_row_and_keeps_a_bounded_subset() {
    let dir = std::env::temp_dir().join(format!("flatcrypt-stream-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("trajectory.csv");
    let mut rec = Recording::new(["x"], ["x_ref"], ["u"])
        .unwrap()
        .streaming(&csv, 10)
        .unwrap();
    for k in 0..1000 {
        rec.push("clear", k as f64, &[k as f64], &[0.0], &[0.0])
            .unwrap();
    }
    for k in 0..5 {
        rec.push("encrypted", k as f64, &[k as f64], &[0.0], &[0.0])
            .unwrap();
    }
    rec.write_csv(&csv).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 1000 + 5, "every row in the file");
    assert!(text.starts_with("mode,t,x,x_ref,u\n"));
    let kept: Vec<f64> = rec.mode_rows("clear").map(|r| r.t).collect();
    assert!(kept.len() <= 10 && kept.len() >= 5, "{kept:?}");
    assert_eq!(kept[0], 0.0);
    // Evenly spaced: one stride between every two kept rows.
    let stride = kept[1] - kept[0];
    assert!(kept.windows(2).all(|w| w[1] - w[0] == stride), "{kept:?}");
    assert_eq!(
        rec.mode_rows("encrypted").count(),
        5,
        "a short mode is kept whole"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
