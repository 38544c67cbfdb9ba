//! `flatcrypt cloud` and `flatcrypt plant` as two programs on 127.0.0.1:
//! two plants of different systems at once, each encrypted trajectory within
//! 1e-4 of the clear simulation, garbage on the port survived, and the cloud
//! stops cleanly on SIGTERM.

use std::io::Write;
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_flatcrypt");

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn dir(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("flatcrypt-net-{}-{name}", std::process::id()))
}

/// A cloud process, killed if the test ends early.
struct Cloud(Option<Child>);

impl Drop for Cloud {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The cloud on `port`, once it accepts connections (bounded wait).
fn start_cloud(port: u16) -> Cloud {
    let child = Command::new(BIN)
        .args(["cloud", "--listen", &format!("tcp/127.0.0.1:{port}")])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let cloud = Cloud(Some(child));
    let until = Instant::now() + Duration::from_secs(20);
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(Instant::now() < until, "the cloud did not start listening");
        std::thread::sleep(Duration::from_millis(20));
    }
    cloud
}

fn states(csv: &Path, mode: &str) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let n = header.iter().take_while(|c| !c.ends_with("_ref")).count() - 2;
    lines
        .filter(|l| l.starts_with(&format!("{mode},")))
        .map(|l| {
            l.split(',')
                .skip(2)
                .take(n)
                .map(|x| x.parse().unwrap())
                .collect()
        })
        .collect()
}

fn plant(system: &str, port: u16, out: &Path) -> Child {
    Command::new(BIN)
        .args([
            "plant",
            system,
            "--connect",
            &format!("tcp/127.0.0.1:{port}"),
        ])
        .args(["--horizon", "3", "--quiet", "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn two_plants_at_once_track_the_clear_simulation() {
    let port = free_port();
    let mut guard = start_cloud(port);
    // Garbage first: random bytes and an oversized length prefix.
    for junk in [vec![0x5a; 4096], u64::MAX.to_le_bytes().to_vec()] {
        let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
        let _ = s.write_all(&junk);
    }
    let systems = ["unicycle", "double-integrator"];
    let plants: Vec<(Child, PathBuf)> = systems
        .iter()
        .map(|s| {
            let out = dir(s);
            (plant(s, port, &out), out)
        })
        .collect();
    for ((child, out), system) in plants.into_iter().zip(systems) {
        let done = child.wait_with_output().unwrap();
        assert!(
            done.status.success(),
            "{system}: {}",
            String::from_utf8_lossy(&done.stderr)
        );
        let clear_dir = dir(&format!("{system}-clear"));
        let clear = Command::new(BIN)
            .args([
                "simulate",
                system,
                "--mode",
                "clear",
                "--horizon",
                "3",
                "--quiet",
                "--out",
            ])
            .arg(&clear_dir)
            .output()
            .unwrap();
        assert!(clear.status.success());
        let (enc, reference) = (
            states(&out.join("trajectory.csv"), "encrypted"),
            states(&clear_dir.join("trajectory.csv"), "clear"),
        );
        assert_eq!(enc.len(), 300, "{system}: a row for every sample");
        assert_eq!(enc.len(), reference.len());
        let worst = enc
            .iter()
            .zip(&reference)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
            .fold(0.0, f64::max);
        assert!(worst <= 1e-4, "{system}: |encrypted − clear| = {worst:e}");
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap())
                .unwrap();
        assert!(report["network"]["rtt_ms"]["p50"].as_f64().unwrap() > 0.0);
        assert!(report["network"]["setup_bytes"].as_u64().unwrap() > 0);
        let _ = std::fs::remove_dir_all(&out);
        let _ = std::fs::remove_dir_all(&clear_dir);
    }
    // SIGTERM: a clean exit, with a line per session on stderr.
    let mut cloud = guard.0.take().unwrap();
    let term = Command::new("kill")
        .args(["-TERM", &cloud.id().to_string()])
        .status()
        .unwrap();
    assert!(term.success());
    let until = Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(s) = cloud.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < until, "the cloud did not stop on SIGTERM");
        std::thread::sleep(Duration::from_millis(20));
    };
    let log = String::from_utf8_lossy(&cloud.wait_with_output().unwrap().stderr).into_owned();
    assert!(status.success(), "{log}");
    assert_eq!(
        log.matches("closed by the plant after 300 samples").count(),
        2,
        "{log}"
    );
    assert!(log.contains("link refused"), "{log}");
}

#[test]
fn a_plant_without_a_cloud_fails_with_a_clear_error() {
    let out = Command::new(BIN)
        .args([
            "plant",
            "unicycle",
            "--connect",
            &format!("tcp/127.0.0.1:{}", free_port()),
        ])
        .args(["--timeout", "2", "--quiet"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("error"));
}
