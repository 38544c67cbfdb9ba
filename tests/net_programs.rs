//! `flatcrypt cloud` and `flatcrypt plant` as programs on 127.0.0.1 over
//! the Zenoh link: two plants of different systems at once after garbage
//! on the port and on the cloud's key expressions, each encrypted
//! trajectory within 1e-4 of the clear simulation; a cloud killed and
//! restarted under a real-time plant; a killed plant's session freed; an
//! unauthenticated plant refused under TLS; a clean stop on SIGTERM.
#![cfg(feature = "net")]

mod net_support;

use net_support::free_port;
use net_support::tls::{Ca, TempDir};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Wait;

const BIN: &str = env!("CARGO_BIN_EXE_flatcrypt");

/// A cloud process on a port, killed if the test ends early; its stderr
/// is collected as it comes.
struct Cloud {
    child: Option<Child>,
    args: Vec<String>,
    log: Arc<Mutex<String>>,
    reader: Option<std::thread::JoinHandle<()>>,
}

impl Cloud {
    /// Starts `flatcrypt cloud --listen tcp/127.0.0.1:PORT ARGS…` and waits
    /// (bounded) until the port accepts connections.
    fn start(port: u16, proto: &str, args: &[String]) -> Cloud {
        let mut child = Command::new(BIN)
            .args(["cloud", "--listen", &format!("{proto}/127.0.0.1:{port}")])
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let log = Arc::new(Mutex::new(String::new()));
        let stderr = child.stderr.take().unwrap();
        let sink = log.clone();
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                let mut log = sink.lock().unwrap();
                log.push_str(&line);
                log.push('\n');
            }
        });
        let until = Instant::now() + Duration::from_secs(20);
        while TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(Instant::now() < until, "the cloud did not start listening");
            std::thread::sleep(Duration::from_millis(20));
        }
        Cloud {
            child: Some(child),
            args: args.to_vec(),
            log,
            reader: Some(reader),
        }
    }

    /// Waits (bounded) until the cloud's log has `count` lines with `text`.
    fn wait_for(&self, text: &str, count: usize, within: Duration) {
        let until = Instant::now() + within;
        while self.log.lock().unwrap().matches(text).count() < count {
            assert!(
                Instant::now() < until,
                "no {text:?} in the cloud's log within {within:?}: {}",
                self.log.lock().unwrap()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// SIGTERM, then its stderr after a clean exit (bounded wait).
    fn stop(mut self) -> String {
        let child = self.child.take().unwrap();
        signal(&child, "TERM");
        let out = wait_bounded(child, Duration::from_secs(10));
        let _ = self.reader.take().unwrap().join();
        let log = self.log.lock().unwrap().clone();
        assert!(out.status.success(), "the cloud's exit on SIGTERM: {log}");
        log
    }

    /// SIGKILL (no goodbye), returning nothing.
    fn kill(mut self) {
        let mut child = self.child.take().unwrap();
        let _ = child.kill();
        let _ = child.wait();
    }
}

impl Drop for Cloud {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// The child's output once it exits, killing it after `within`.
fn wait_bounded(mut child: Child, within: Duration) -> Output {
    let until = Instant::now() + within;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > until {
            let _ = child.kill();
            panic!("{} did not exit within {within:?}", child.id());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn plant(system: &str, port: u16, out: &Path, args: &[&str]) -> Child {
    Command::new(BIN)
        .args(["plant", system, "--connect"])
        .arg(format!("tcp/127.0.0.1:{port}"))
        .args(args)
        .args(["--quiet", "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// (state, reference) rows of one mode in a trajectory.csv.
fn rows(csv: &Path, mode: &str) -> Vec<(Vec<f64>, Vec<f64>)> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let n = header.iter().take_while(|c| !c.ends_with("_ref")).count() - 2;
    lines
        .filter(|l| l.starts_with(&format!("{mode},")))
        .map(|l| {
            let v: Vec<f64> = l.split(',').skip(2).map(|x| x.parse().unwrap()).collect();
            (v[..n].to_vec(), v[n..2 * n].to_vec())
        })
        .collect()
}

fn report(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

/// Undecodable payloads on the cloud's key expressions, from another Zenoh
/// client; each gets a reply (an error), none a crash.
fn zenoh_garbage(port: u16) {
    let mut c = zenoh::Config::default();
    for (k, v) in [
        ("mode", "\"client\"".to_string()),
        ("connect/endpoints", format!("[\"tcp/127.0.0.1:{port}\"]")),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "false".into()),
    ] {
        c.insert_json5(k, &v).unwrap();
    }
    let z = zenoh::open(c).wait().unwrap();
    for (key, payload) in [
        ("flatcrypt/cloud/setup", vec![0xde, 0xad]),
        ("flatcrypt/cloud/setup", vec![0u8; 100_000]),
        (
            "flatcrypt/cloud/session/00000000000000ff/step",
            b"not a message".to_vec(),
        ),
        ("flatcrypt/cloud/anything", vec![1, 2, 3]),
    ] {
        let replies = z
            .get(key)
            .payload(payload)
            .timeout(Duration::from_secs(5))
            .wait()
            .unwrap();
        let reply = replies.recv_timeout(Duration::from_secs(6));
        assert!(
            matches!(reply, Ok(Some(_))),
            "{key}: the cloud answers garbage (with an error)"
        );
    }
    z.close().wait().unwrap();
}

fn tmp(name: &str) -> TempDir {
    TempDir::new(&format!("net-programs-{name}"))
}

#[test]
fn two_plants_at_once_track_the_clear_simulation() {
    let port = free_port();
    let cloud = Cloud::start(port, "tcp", &[]);
    // Garbage on the port: random bytes, an oversized length prefix.
    for junk in [vec![0x5a; 4096], u64::MAX.to_le_bytes().to_vec()] {
        let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
        s.set_read_timeout(Some(Duration::from_millis(300)))
            .unwrap();
        let _ = s.write_all(&junk);
        let _ = s.read(&mut [0u8; 64]);
    }
    zenoh_garbage(port);

    let systems = ["unicycle", "double-integrator"];
    let dirs: Vec<TempDir> = systems.iter().map(|s| tmp(s)).collect();
    let plants: Vec<Child> = systems
        .iter()
        .zip(&dirs)
        .map(|(s, d)| plant(s, port, &d.0, &["--horizon", "3"]))
        .collect();
    for ((child, out), system) in plants.into_iter().zip(&dirs).zip(systems) {
        let done = wait_bounded(child, Duration::from_secs(300));
        assert!(
            done.status.success(),
            "{system}: {}",
            String::from_utf8_lossy(&done.stderr)
        );
        let clear_dir = tmp(&format!("{system}-clear"));
        let clear = Command::new(BIN)
            .args(["simulate", system, "--mode", "clear", "--horizon", "3"])
            .args(["--quiet", "--out"])
            .arg(&clear_dir.0)
            .output()
            .unwrap();
        assert!(clear.status.success());
        let enc = rows(&out.0.join("trajectory.csv"), "encrypted");
        let reference = rows(&clear_dir.0.join("trajectory.csv"), "clear");
        assert_eq!(enc.len(), 300, "{system}: a row for every sample");
        assert_eq!(enc.len(), reference.len());
        let worst = enc
            .iter()
            .zip(&reference)
            .flat_map(|((a, _), (b, _))| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
            .fold(0.0, f64::max);
        assert!(worst <= 1e-4, "{system}: |encrypted − clear| = {worst:e}");
        let r = report(&out.0);
        let n = &r["network"];
        assert!(n["rtt_ms"]["p50"].as_f64().unwrap() > 0.0, "{r}");
        assert!(n["setup_bytes"].as_u64().unwrap() > 0);
        assert_eq!(n["fallback_samples"], 0);
        assert_eq!(n["reconnects"], 0);
    }
    let log = cloud.stop();
    assert_eq!(log.matches(": opened").count(), 2, "{log}");
    assert_eq!(
        log.matches("closed by its plant; freed").count(),
        2,
        "{log}"
    );
    assert!(log.contains("refused (Malformed)"), "{log}");
    assert!(log.contains("0 sessions open"), "{log}");
}

/// The acceptance run: the cloud SIGKILLed about 3 s into a real-time
/// unicycle run and restarted about 1 s later on the same endpoint.
#[test]
fn a_cloud_killed_and_restarted_mid_run_is_survived() {
    let port = free_port();
    let cloud = Cloud::start(port, "tcp", &[]);
    let out = tmp("restart");
    let args = [
        "--pace",
        "realtime",
        "--period",
        "0.05",
        "--horizon",
        "15",
        "--timeout",
        "1",
    ];
    let child = plant("unicycle", port, &out.0, &args);
    cloud.wait_for(": opened", 1, Duration::from_secs(120));
    std::thread::sleep(Duration::from_secs(3));
    let args = cloud.args.clone();
    cloud.kill();
    std::thread::sleep(Duration::from_secs(1));
    let cloud = Cloud::start(port, "tcp", &args);
    let done = wait_bounded(child, Duration::from_secs(120));
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert!(done.status.success(), "{stderr}");
    let r = report(&out.0);
    let n = &r["network"];
    assert!(n["reconnects"].as_u64().unwrap() >= 1, "{r}\n{stderr}");
    assert!(n["fallback_samples"].as_u64().unwrap() > 0, "{r}");
    assert!(n["deadline_misses"].as_u64().unwrap() > 0, "{r}");
    assert_eq!(n["observer_restarts"], n["reconnects"], "{r}");
    assert!(
        stderr.contains("session opened again under fresh keys"),
        "{stderr}"
    );
    let enc = rows(&out.0.join("trajectory.csv"), "encrypted");
    assert_eq!(enc.len(), 300, "a row for every sample");
    let (x, x_ref) = enc.last().unwrap();
    let err = ((x[0] - x_ref[0]).powi(2) + (x[1] - x_ref[1]).powi(2)).sqrt();
    assert!(err < 5e-2, "final tracking error {err:e}");
    let log = cloud.stop();
    assert!(log.contains(": opened"), "{log}");
}

#[test]
fn a_killed_plant_frees_its_session() {
    let port = free_port();
    let cloud = Cloud::start(port, "tcp", &["--idle-timeout".into(), "1".into()]);
    let out = tmp("killed");
    let child = plant("unicycle", port, &out.0, &["--horizon", "60"]);
    cloud.wait_for(": opened", 1, Duration::from_secs(120));
    std::thread::sleep(Duration::from_secs(1));
    signal(&child, "KILL");
    let _ = wait_bounded(child, Duration::from_secs(10));
    cloud.wait_for("past the idle timeout; freed", 1, Duration::from_secs(10));
    let log = cloud.stop();
    assert!(log.contains("0 sessions open"), "{log}");
}

#[test]
fn under_tls_only_a_plant_with_a_certificate_of_the_ca_gets_a_session() {
    let dir = tmp("tls");
    let ca = Ca::new(&dir.0, "test-ca");
    let rogue_ca = Ca::new(&dir.0, "rogue-ca");
    let tls_args = |f: &flatcrypt::closed_loop::net::TlsFiles| -> Vec<String> {
        vec![
            "--tls-cert".into(),
            f.cert.display().to_string(),
            "--tls-key".into(),
            f.key.display().to_string(),
            "--tls-ca".into(),
            f.ca.display().to_string(),
        ]
    };
    let port = free_port();
    let cloud = Cloud::start(port, "tls", &tls_args(&ca.leaf(&dir.0, "cloud")));
    let run = |extra: Vec<String>| {
        let out = tmp("tls-plant");
        let child = Command::new(BIN)
            .args(["plant", "unicycle", "--connect"])
            .arg(format!("tls/127.0.0.1:{port}"))
            .args(extra)
            .args([
                "--horizon",
                "0.5",
                "--connect-timeout",
                "2",
                "--timeout",
                "2",
            ])
            .args(["--setup-timeout", "5", "--quiet", "--out"])
            .arg(&out.0)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        wait_bounded(child, Duration::from_secs(120))
    };
    let good = run(tls_args(&ca.leaf(&dir.0, "plant")));
    assert!(
        good.status.success(),
        "{}",
        String::from_utf8_lossy(&good.stderr)
    );
    let mut rogue = rogue_ca.leaf(&dir.0, "rogue");
    rogue.ca = ca.cert.clone();
    let refused = run(tls_args(&rogue));
    assert!(
        !refused.status.success(),
        "a rogue certificate got a session"
    );
    // No certificate at all: the endpoint asks for TLS files.
    let bare = run(Vec::new());
    assert!(!bare.status.success());
    assert!(String::from_utf8_lossy(&bare.stderr).contains("tls"));
    let log = cloud.stop();
    assert_eq!(log.matches(": opened").count(), 1, "{log}");
}

#[test]
fn a_plant_without_a_cloud_fails_with_a_clear_error() {
    let out = tmp("alone");
    let child = plant(
        "unicycle",
        free_port(),
        &out.0,
        &["--connect-timeout", "1", "--timeout", "1"],
    );
    let done = wait_bounded(child, Duration::from_secs(60));
    assert!(!done.status.success());
    assert!(String::from_utf8_lossy(&done.stderr).contains("error"));
}
