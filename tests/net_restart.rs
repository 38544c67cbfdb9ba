//! A real-time plant survives its cloud killed and restarted mid-run. In
//! its own test binary, so that nothing else of the suite shares the CPU
//! with its 50 ms deadlines.
#![cfg(feature = "net")]

mod net_support;

use net_support::free_port;
use net_support::programs::*;
use std::time::Duration;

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
    assert!(err < 5e-2, "final tracking error {err:e}: {r}");
    let log = cloud.stop();
    assert!(log.contains(": opened"), "{log}");
}
