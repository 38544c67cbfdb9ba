//! The `flatcrypt` programs as child processes on 127.0.0.1: a cloud
//! whose stderr is collected as it comes, plants, bounded waits, and the
//! files they write.

use super::tls::TempDir;
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Wait;

pub const BIN: &str = env!("CARGO_BIN_EXE_flatcrypt");

/// A cloud process on a port, killed if the test ends early; its stderr
/// is collected as it comes.
pub struct Cloud {
    child: Option<Child>,
    pub args: Vec<String>,
    log: Arc<Mutex<String>>,
    reader: Option<std::thread::JoinHandle<()>>,
}

impl Cloud {
    /// Starts `flatcrypt cloud --listen tcp/127.0.0.1:PORT ARGS…` and waits
    /// (bounded) until the port accepts connections.
    pub fn start(port: u16, proto: &str, args: &[String]) -> Cloud {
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
    pub fn wait_for(&self, text: &str, count: usize, within: Duration) {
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
    pub fn stop(mut self) -> String {
        let child = self.child.take().unwrap();
        signal(&child, "TERM");
        let out = wait_bounded(child, Duration::from_secs(10));
        let _ = self.reader.take().unwrap().join();
        let log = self.log.lock().unwrap().clone();
        assert!(out.status.success(), "the cloud's exit on SIGTERM: {log}");
        log
    }

    /// SIGKILL (no goodbye), returning nothing.
    pub fn kill(mut self) {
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

pub fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// The child's output once it exits, killing it after `within`.
pub fn wait_bounded(mut child: Child, within: Duration) -> Output {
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

pub fn plant(system: &str, port: u16, out: &Path, args: &[&str]) -> Child {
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
pub fn rows(csv: &Path, mode: &str) -> Vec<(Vec<f64>, Vec<f64>)> {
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

pub fn report(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

/// Undecodable payloads on the cloud's key expressions, from another Zenoh
/// client; each gets a reply (an error), none a crash.
pub fn zenoh_garbage(port: u16) {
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

pub fn tmp(name: &str) -> TempDir {
    TempDir::new(&format!("net-programs-{name}"))
}
