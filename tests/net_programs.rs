//! `flatcrypt cloud` and `flatcrypt plant` as programs on 127.0.0.1 over
//! the Zenoh link: two plants of different systems at once after garbage
//! on the port and on the cloud's key expressions, each encrypted
//! trajectory within 1e-4 of the clear simulation; a killed plant's
//! session freed; an unauthenticated plant refused under TLS; endless runs
//! stopped by a signal; a clean stop on SIGTERM. (The cloud killed under a
//! real-time plant: `tests/net_restart.rs`.)
#![cfg(feature = "net")]

mod net_support;

use net_support::free_port;
use net_support::programs::*;
use net_support::tls::{Ca, TempDir};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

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

/// `--horizon inf` runs until a signal; on SIGINT the plant ends after its
/// current sample and writes what ran, a row for every sample. `simulate`
/// does the same in one process.
#[test]
fn endless_runs_stop_on_a_signal_and_write_what_ran() {
    let port = free_port();
    let cloud = Cloud::start(port, "tcp", &[]);
    let out = tmp("endless-plant");
    let plant = plant("unicycle", port, &out.0, &["--horizon", "inf"]);
    let sim_out = tmp("endless-sim");
    let sim = Command::new(BIN)
        .args([
            "simulate",
            "unicycle",
            "--mode",
            "clear",
            "--horizon",
            "inf",
        ])
        .args(["--quiet", "--out"])
        .arg(&sim_out.0)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    cloud.wait_for(": opened", 1, Duration::from_secs(120));
    std::thread::sleep(Duration::from_secs(2));
    for (child, dir) in [(plant, &out), (sim, &sim_out)] {
        signal(&child, "INT");
        let done = wait_bounded(child, Duration::from_secs(60));
        let stderr = String::from_utf8_lossy(&done.stderr);
        assert!(done.status.success(), "{stderr}");
        let r = report(&dir.0);
        let steps = r["steps"].as_u64().unwrap();
        assert!(steps > 10, "{r}");
        let csv = std::fs::read_to_string(dir.0.join("trajectory.csv")).unwrap();
        assert_eq!(
            csv.lines().count() as u64,
            steps + 1,
            "a row for every sample"
        );
    }
    let log = cloud.stop();
    assert!(log.contains("closed by its plant; freed"), "{log}");
}

/// A fleet that fits one set of ciphertexts runs as one session: every
/// robot in the same ciphertexts, a row per robot and sample.
#[test]
fn a_fleet_of_one_set_runs_as_one_session() {
    let port = free_port();
    let cloud = Cloud::start(port, "tcp", &[]);
    let out = tmp("fleet");
    let child = plant(
        "unicycle",
        port,
        &out.0,
        &["--robots", "16", "--horizon", "0.5"],
    );
    let done = wait_bounded(child, Duration::from_secs(300));
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let r = report(&out.0);
    assert_eq!(r["fleet"]["robots"], 16, "{r}");
    assert_eq!(r["fleet"]["ciphertext_sets"], 1, "{r}");
    assert!(
        r["fleet"]
            .get("max_abs_encrypted_minus_clear")
            .is_none_or(|v| v.is_null()),
        "{r}"
    );
    assert_eq!(r["network"]["fallback_samples"], 0, "{r}");
    let csv = std::fs::read_to_string(out.0.join("trajectory.csv")).unwrap();
    assert!(csv.starts_with("mode,robot,t,"));
    assert_eq!(
        csv.lines().count(),
        1 + 16 * 50,
        "a row per robot and sample"
    );
    let log = cloud.stop();
    assert_eq!(log.matches(": opened").count(), 1, "{log}");
}
