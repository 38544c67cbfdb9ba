//! Trajectory recording and `trajectory.csv`.
//!
//! A run records one row per sample and per mode (`clear`, `quantized`,
//! `encrypted`, ...) as it goes. The file is the evidence of a run, so a
//! failed run must still leave what it recorded: [`Recording::write_csv_then`]
//! writes the partial recording and then hands back the run's own outcome.
//!
//! A recording can also stream ([`Recording::streaming`]): every row goes
//! to the file as it comes (flushed at least once a second), and memory
//! holds at most a bounded number of rows per mode, thinned evenly over
//! the run (every 2nd, then 4th, … row), for the figures and the report.
//! That is how a plant that runs for hours keeps its memory flat.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Why recording or writing failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// A row's group of values does not match the number of column names.
    #[error("{group} row has {got} values, expected {expected}")]
    Width {
        /// `"state"`, `"reference"` or `"input"`.
        group: &'static str,
        /// Number of column names of that group.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
    /// A name contains a comma, quote or line break, which would break the
    /// CSV header.
    #[error("column or mode name {name:?} contains a CSV delimiter")]
    BadName {
        /// The offending name.
        name: String,
    },
    /// The asked-for column or mode does not exist.
    #[error("no column or mode named {name:?}")]
    Missing {
        /// The name looked up.
        name: String,
    },
    /// Writing the file failed.
    #[error("writing {path}: {source}")]
    Io {
        /// File being written.
        path: PathBuf,
        /// Underlying I/O error.
        source: std::io::Error,
    },
}

/// One sample of one mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Which loop produced it (`clear`, `encrypted`, ...).
    pub mode: String,
    /// Which robot of a fleet (0 for a single robot).
    pub robot: usize,
    /// Sample time.
    pub t: f64,
    /// Plant state values, in the order of [`Recording::state_names`].
    pub state: Vec<f64>,
    /// Reference values, in the order of [`Recording::reference_names`].
    pub reference: Vec<f64>,
    /// Applied inputs, in the order of [`Recording::input_names`].
    pub input: Vec<f64>,
}

/// A system-agnostic table of trajectories: named columns, rows of numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    state_names: Vec<String>,
    reference_names: Vec<String>,
    input_names: Vec<String>,
    rows: Vec<Row>,
    /// Which robots get rows (every robot unless a fleet chose).
    selection: Selection,
    /// Every robot's states, when kept (fleets: the report compares every
    /// robot, while only the selected ones are written).
    trace: Option<Trace>,
    stream: Option<Stream>,
}

/// Where a streaming recording's rows go, and how it thins what it keeps.
#[derive(Debug, Clone)]
struct Stream {
    file: Arc<Mutex<CsvFile>>,
    /// Rows kept in memory per mode, at most.
    keep: usize,
    /// Per mode: rows seen, every how many a row is kept, rows kept.
    thinning: Vec<(String, u64, u64, usize)>,
}

/// The stream is where rows also go, not part of the recorded data.
impl PartialEq for Stream {
    fn eq(&self, _: &Stream) -> bool {
        true
    }
}

#[derive(Debug)]
struct CsvFile {
    path: PathBuf,
    out: std::io::BufWriter<std::fs::File>,
    flushed: Instant,
    /// The first write error; reported when the run ends.
    failed: Option<std::io::Error>,
}

impl CsvFile {
    fn write(&mut self, text: &str) {
        if self.failed.is_some() {
            return;
        }
        let mut done = self.out.write_all(text.as_bytes());
        if done.is_ok() && self.flushed.elapsed() >= Duration::from_secs(1) {
            done = self.out.flush();
            self.flushed = Instant::now();
        }
        if let Err(e) = done {
            self.failed = Some(e);
        }
    }

    fn finish(&mut self) -> Result<(), RecordError> {
        let flushed = match self.failed.take() {
            Some(e) => Err(e),
            None => self.out.flush(),
        };
        flushed.map_err(|source| RecordError::Io {
            path: self.path.clone(),
            source,
        })
    }
}

/// Which robots of a fleet a recording keeps rows of.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Selection {
    /// Every robot.
    #[default]
    All,
    /// The first n robots.
    First(usize),
    /// These robots.
    Robots(Vec<usize>),
}

impl Selection {
    /// Whether `robot` gets rows.
    pub fn contains(&self, robot: usize) -> bool {
        match self {
            Selection::All => true,
            Selection::First(n) => robot < *n,
            Selection::Robots(r) => r.contains(&robot),
        }
    }
}

/// Every robot's trajectory of every mode, states only, sample by sample:
/// what fleet statistics are computed from without a row per robot.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// (mode, robot) → the robot's trace in that mode.
    pub robots: std::collections::BTreeMap<(String, usize), RobotTrace>,
}

/// One robot's trajectory in one mode.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RobotTrace {
    /// The states of every sample, one after the other.
    pub states: Vec<f64>,
    /// The reference state at the last sample.
    pub last_reference: Vec<f64>,
}

impl RobotTrace {
    /// The state at the last sample (empty before the first).
    pub fn last_state(&self, n: usize) -> &[f64] {
        &self.states[self.states.len().saturating_sub(n)..]
    }
}

/// Which group of columns a name belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    /// Plant state.
    State,
    /// Reference trajectory.
    Reference,
    /// Applied input.
    Input,
}

impl Recording {
    /// An empty recording with the given column names (for the unicycle:
    /// `x, y, theta, v` / `x_ref, y_ref, theta_ref, ...` / `v_dot, omega`).
    pub fn new(
        state_names: impl IntoIterator<Item = impl Into<String>>,
        reference_names: impl IntoIterator<Item = impl Into<String>>,
        input_names: impl IntoIterator<Item = impl Into<String>>,
    ) -> Result<Self, RecordError> {
        let collect = |names: Vec<String>| -> Result<Vec<String>, RecordError> {
            match names.iter().find(|n| !csv_safe(n)) {
                Some(bad) => Err(RecordError::BadName { name: bad.clone() }),
                None => Ok(names),
            }
        };
        Ok(Recording {
            state_names: collect(state_names.into_iter().map(Into::into).collect())?,
            reference_names: collect(reference_names.into_iter().map(Into::into).collect())?,
            input_names: collect(input_names.into_iter().map(Into::into).collect())?,
            rows: Vec::new(),
            selection: Selection::All,
            trace: None,
            stream: None,
        })
    }

    /// This (empty) recording, streaming every row to `path` as it comes
    /// and keeping at most `keep` rows per mode in memory (thinned evenly).
    pub fn streaming(mut self, path: &Path, keep: usize) -> Result<Self, RecordError> {
        let io = |source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
        out.write_all(self.header().as_bytes()).map_err(io)?;
        out.flush().map_err(io)?;
        self.stream = Some(Stream {
            file: Arc::new(Mutex::new(CsvFile {
                path: path.to_path_buf(),
                out,
                flushed: Instant::now(),
                failed: None,
            })),
            keep: keep.max(2),
            thinning: Vec::new(),
        });
        Ok(self)
    }

    /// This recording keeping rows of the robots `selection` names only,
    /// and every robot's states in a [`Trace`] (a fleet's recording: the
    /// file carries a `robot` column).
    pub fn for_fleet(mut self, selection: Selection) -> Self {
        self.selection = selection;
        self.trace = Some(Trace::default());
        self
    }

    /// Whether this is a fleet's recording (a `robot` column, a trace).
    pub fn is_fleet(&self) -> bool {
        self.trace.is_some()
    }

    /// Every robot's states, when kept.
    pub fn trace(&self) -> Option<&Trace> {
        self.trace.as_ref()
    }

    /// An empty recording with the same columns, selection and tracing
    /// (what a parallel set of a fleet records into).
    pub fn empty_like(&self) -> Self {
        Recording {
            rows: Vec::new(),
            trace: self.trace.as_ref().map(|_| Trace::default()),
            ..self.clone_columns()
        }
    }

    fn clone_columns(&self) -> Self {
        Recording {
            state_names: self.state_names.clone(),
            reference_names: self.reference_names.clone(),
            input_names: self.input_names.clone(),
            rows: Vec::new(),
            selection: self.selection.clone(),
            trace: None,
            stream: None,
        }
    }

    /// Robot `robot`'s rows alone, as a one-robot recording (what the
    /// single-robot figures of a fleet are drawn from).
    pub fn only_robot(&self, robot: usize) -> Recording {
        Recording {
            rows: self
                .rows
                .iter()
                .filter(|r| r.robot == robot)
                .cloned()
                .collect(),
            selection: Selection::All,
            ..self.clone_columns()
        }
    }

    /// `other`'s rows appended and its trace merged (a fleet's sets, in
    /// order).
    pub fn absorb(&mut self, other: Recording) {
        for row in other.rows {
            self.keep(row);
        }
        if let (Some(mine), Some(theirs)) = (self.trace.as_mut(), other.trace) {
            mine.robots.extend(theirs.robots);
        }
    }

    /// Append one sample; each group must have one value per column name.
    pub fn push(
        &mut self,
        mode: &str,
        t: f64,
        state: &[f64],
        reference: &[f64],
        input: &[f64],
    ) -> Result<(), RecordError> {
        self.push_robot(mode, 0, t, state, reference, input)
    }

    /// [`Recording::push`] for robot `robot` of a fleet: a row if the
    /// selection keeps it, and its states in the trace if one is kept.
    pub fn push_robot(
        &mut self,
        mode: &str,
        robot: usize,
        t: f64,
        state: &[f64],
        reference: &[f64],
        input: &[f64],
    ) -> Result<(), RecordError> {
        if !csv_safe(mode) {
            return Err(RecordError::BadName { name: mode.into() });
        }
        for (group, names, values) in [
            ("state", &self.state_names, state),
            ("reference", &self.reference_names, reference),
            ("input", &self.input_names, input),
        ] {
            if names.len() != values.len() {
                return Err(RecordError::Width {
                    group,
                    expected: names.len(),
                    got: values.len(),
                });
            }
        }
        if let Some(trace) = self.trace.as_mut() {
            let entry = trace.robots.entry((mode.to_string(), robot)).or_default();
            entry.states.extend_from_slice(state);
            entry.last_reference = reference.to_vec();
        }
        if !self.selection.contains(robot) {
            return Ok(());
        }
        self.keep(Row {
            mode: mode.into(),
            robot,
            t,
            state: state.to_vec(),
            reference: reference.to_vec(),
            input: input.to_vec(),
        });
        Ok(())
    }

    /// A checked row: into memory, or to the stream (and, thinned, memory).
    fn keep(&mut self, row: Row) {
        let fleet = self.is_fleet();
        let Some(stream) = &mut self.stream else {
            self.rows.push(row);
            return;
        };
        let mut line = String::new();
        csv_line(&mut line, &row, fleet);
        stream
            .file
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .write(&line);
        let at = match stream.thinning.iter().position(|(m, ..)| *m == row.mode) {
            Some(i) => i,
            None => {
                stream.thinning.push((row.mode.clone(), 0, 1, 0));
                stream.thinning.len() - 1
            }
        };
        let (_, seen, every, kept) = &mut stream.thinning[at];
        *seen += 1;
        if !(*seen - 1).is_multiple_of(*every) {
            return;
        }
        let mode = row.mode.clone();
        self.rows.push(row);
        *kept += 1;
        if *kept > stream.keep {
            // Keep every other row of this mode, and from now on every
            // other row of those it would have kept.
            let mut k = 0usize;
            self.rows.retain(|r| {
                if r.mode != mode {
                    return true;
                }
                k += 1;
                (k - 1).is_multiple_of(2)
            });
            *kept = k.div_ceil(2);
            *every *= 2;
        }
    }

    /// Names of the state columns.
    pub fn state_names(&self) -> &[String] {
        &self.state_names
    }

    /// Names of the reference columns.
    pub fn reference_names(&self) -> &[String] {
        &self.reference_names
    }

    /// Names of the input columns.
    pub fn input_names(&self) -> &[String] {
        &self.input_names
    }

    /// All rows, in recording order.
    pub fn rows(&self) -> &[Row] {
        &self.rows
    }

    /// The distinct modes, in order of first appearance.
    pub fn modes(&self) -> Vec<&str> {
        let mut modes: Vec<&str> = Vec::new();
        for row in &self.rows {
            if !modes.contains(&row.mode.as_str()) {
                modes.push(&row.mode);
            }
        }
        modes
    }

    /// The rows of one mode, in time order as recorded.
    pub fn mode_rows<'a>(&'a self, mode: &'a str) -> impl Iterator<Item = &'a Row> + 'a {
        self.rows.iter().filter(move |r| r.mode == mode)
    }

    /// Where a column lives: its group and index within the group.
    pub fn locate(&self, name: &str) -> Result<(Group, usize), RecordError> {
        [
            (Group::State, &self.state_names),
            (Group::Reference, &self.reference_names),
            (Group::Input, &self.input_names),
        ]
        .into_iter()
        .find_map(|(g, names)| names.iter().position(|n| n == name).map(|i| (g, i)))
        .ok_or_else(|| RecordError::Missing { name: name.into() })
    }

    /// One column of one mode as `(t, value)` pairs, ready for plotting.
    pub fn series(&self, mode: &str, column: &str) -> Result<Vec<(f64, f64)>, RecordError> {
        let (group, i) = self.locate(column)?;
        Ok(self
            .mode_rows(mode)
            .map(|r| (r.t, group_values(r, group)[i]))
            .collect())
    }

    /// The CSV header line `mode,t,<states>,<references>,<inputs>`
    /// (`mode,robot,t,…` for a fleet).
    fn header(&self) -> String {
        let mut out = String::from(if self.is_fleet() {
            "mode,robot,t"
        } else {
            "mode,t"
        });
        for name in self
            .state_names
            .iter()
            .chain(&self.reference_names)
            .chain(&self.input_names)
        {
            out.push(',');
            out.push_str(name);
        }
        out.push('\n');
        out
    }

    /// The CSV text: the header, one line per row held in memory. Floats
    /// use Rust's shortest round-trip form (`NaN`, `inf` as is).
    pub fn to_csv(&self) -> String {
        let mut out = self.header();
        for row in &self.rows {
            csv_line(&mut out, row, self.is_fleet());
        }
        out
    }

    /// Write [`Recording::to_csv`] to `path` (typically `trajectory.csv`);
    /// a streaming recording instead flushes its own file (`path` unused).
    pub fn write_csv(&self, path: &Path) -> Result<(), RecordError> {
        if let Some(s) = &self.stream {
            return s.file.lock().unwrap_or_else(|p| p.into_inner()).finish();
        }
        std::fs::write(path, self.to_csv()).map_err(|source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Write whatever was recorded, then return the run's `outcome`.
    ///
    /// Intended as the last line of a run: `rec.write_csv_then(path, run(&mut rec))`.
    /// A failed run keeps its own error (the more important one; the partial
    /// file is still attempted). A successful run fails only if writing fails.
    pub fn write_csv_then<T, E: From<RecordError>>(
        &self,
        path: &Path,
        outcome: Result<T, E>,
    ) -> Result<T, E> {
        let written = self.write_csv(path);
        let value = outcome?;
        written?;
        Ok(value)
    }
}

/// Appends `row` as one CSV line (with its robot for a fleet).
fn csv_line(out: &mut String, row: &Row, fleet: bool) {
    out.push_str(&row.mode);
    if fleet {
        let _ = write!(out, ",{}", row.robot);
    }
    for v in std::iter::once(&row.t)
        .chain(&row.state)
        .chain(&row.reference)
        .chain(&row.input)
    {
        // Writing into a String cannot fail.
        let _ = write!(out, ",{v}");
    }
    out.push('\n');
}

/// The values of one group of a row.
pub fn group_values(row: &Row, group: Group) -> &[f64] {
    match group {
        Group::State => &row.state,
        Group::Reference => &row.reference,
        Group::Input => &row.input,
    }
}

fn csv_safe(name: &str) -> bool {
    !name.contains([',', '"', '\n', '\r'])
}
