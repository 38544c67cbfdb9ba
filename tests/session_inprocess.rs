//! Plant and cloud as two parties of a session over a transport: the
//! remote run is the in-process run bit for bit, and the cloud refuses what
//! does not belong (other plans, replays, garbage) and serves on.

use flatcrypt::closed_loop::output::progress::Progress;
use flatcrypt::closed_loop::output::record::Recording;
use flatcrypt::closed_loop::run::{run, run_over};
use flatcrypt::closed_loop::session::messages::{Kind, Message};
use flatcrypt::closed_loop::session::{Framed, Remote, SessionError, serve};
use flatcrypt::closed_loop::transport::{InProcess, Transport};
use flatcrypt::closed_loop::{LoopConfig, Plan, PlanOptions};
use flatcrypt::flat::FlatSystem;
use flatcrypt::flat::systems::{DoubleIntegrator, Unicycle};
use flatcrypt::scalar::Encrypted;
use std::thread;

fn plan<Sys: FlatSystem>(system: &Sys, encrypted_gains: bool) -> Plan {
    let opts = PlanOptions {
        config: LoopConfig {
            horizon: 0.2,
            encrypted_gains,
            ..LoopConfig::default()
        },
        ..PlanOptions::default()
    };
    Plan::new(system, &opts).unwrap()
}

fn recording<Sys: FlatSystem>(system: &Sys) -> Recording {
    let info = system.info();
    Recording::new(
        info.states.iter().copied(),
        info.states.iter().map(|s| format!("{s}_ref")),
        info.inputs.iter().copied(),
    )
    .unwrap()
}

fn plant(plan: &Plan) -> Encrypted {
    plan.plant(Some([9; 32])).unwrap()
}

/// A cloud on its own thread: the cloud program's own `serve` over one
/// link. Returns how many messages it refused.
fn cloud(link: InProcess) -> thread::JoinHandle<u64> {
    thread::spawn(move || serve(link, |_| ()).refused)
}

fn same_run_remote_and_local<Sys: FlatSystem>(system: &Sys, encrypted_gains: bool) {
    let plan = plan(system, encrypted_gains);
    let quiet = Progress::new(0, "", true);
    let mut rec = recording(system);
    let mut local = plant(&plan);
    run(system, &plan, &mut local, "local", &mut rec, &quiet, |_| ()).unwrap();

    let (plant_end, cloud_end) = InProcess::pair(1 << 28);
    let server = cloud(cloud_end);
    let mut remote_plant = plant(&plan);
    let mut remote =
        Remote::open(system, &plan, &mut remote_plant, Framed(plant_end), |_| {}).unwrap();
    assert!(remote.setup_bytes > 0);
    let stats = run_over(system, &plan, &mut remote, "remote", &mut rec, &quiet).unwrap();
    remote.close().unwrap();
    assert_eq!(server.join().unwrap(), 0);
    assert_eq!(stats.steps, plan.steps());
    // The same keys, the same randomness, the same circuit: the same numbers.
    let rows = |m: &str| {
        rec.mode_rows(m)
            .map(|r| r.state.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(rows("local"), rows("remote"));
}

#[test]
fn a_remote_unicycle_is_the_local_one_bit_for_bit() {
    same_run_remote_and_local(&Unicycle::default(), true);
}

#[test]
fn a_remote_double_integrator_with_public_gains_is_the_local_one() {
    same_run_remote_and_local(&DoubleIntegrator::default(), false);
}

#[test]
fn the_cloud_refuses_what_does_not_belong_and_serves_on() {
    let system = Unicycle::default();
    let plan = plan(&system, true);
    let (mut plant_end, cloud_end) = InProcess::pair(1 << 28);
    let server = cloud(cloud_end);
    // Open a session by hand through the plant side, then talk raw bytes.
    let mut p = plant(&plan);
    let mut public = plan.public(&system);
    public.downlink_bits = p.downlink_bits();
    let fingerprint = public.fingerprint();
    let mut setup_blobs = vec![
        serde_json::to_vec(&public).unwrap(),
        p.cloud().evaluation_keys().to_bytes(p.params()),
    ];
    plan.layout
        .gain_lanes(&plan.step_gains)
        .unwrap()
        .map(|l| setup_blobs.push(p.seal(l).unwrap()));
    let setup = Message {
        kind: Kind::Setup,
        fingerprint,
        seq: 0,
        blobs: setup_blobs,
    };
    plant_end.send(&setup.to_bytes()).unwrap();
    assert_eq!(
        Message::from_bytes(&plant_end.recv().unwrap())
            .unwrap()
            .kind,
        Kind::Ready
    );

    let mut ask = |bytes: Vec<u8>| {
        plant_end.send(&bytes).unwrap();
        Message::from_bytes(&plant_end.recv().unwrap()).unwrap()
    };
    let refused = |m: &Message, what: &str| {
        assert_eq!(m.kind, Kind::Refused);
        let why = String::from_utf8_lossy(&m.blobs[0]).into_owned();
        assert!(why.contains(what), "{why}");
    };
    // Garbage, a truncated header, an announced blob longer than the message.
    refused(&ask(vec![0xAB; 100]), "bad magic");
    refused(&ask(b"FCS1\x03".to_vec()), "truncated");
    let mut long = Message {
        kind: Kind::Sample,
        fingerprint,
        seq: 0,
        blobs: vec![vec![1; 8]],
    }
    .to_bytes();
    long[25..29].copy_from_slice(&u32::MAX.to_le_bytes());
    refused(&ask(long), "truncated");
    // Another plan's fingerprint, the wrong number of values, undecodable values.
    refused(
        &ask(Message {
            kind: Kind::Sample,
            fingerprint: fingerprint ^ 1,
            seq: 0,
            blobs: vec![],
        }
        .to_bytes()),
        "fingerprint",
    );
    refused(
        &ask(Message {
            kind: Kind::Sample,
            fingerprint,
            seq: 0,
            blobs: vec![],
        }
        .to_bytes()),
        "values",
    );
    refused(
        &ask(Message {
            kind: Kind::Sample,
            fingerprint,
            seq: 0,
            blobs: vec![vec![7; 64]],
        }
        .to_bytes()),
        "",
    );
    // A real sample (one value in the regions layout) is answered; the
    // same sample again is a replay.
    let values = vec![p.seal(&vec![0.25; plan.layout.lanes()]).unwrap()];
    let sample = Message {
        kind: Kind::Sample,
        fingerprint,
        seq: 0,
        blobs: values,
    }
    .to_bytes();
    assert_eq!(ask(sample.clone()).kind, Kind::Reply);
    refused(&ask(sample), "replayed");
    plant_end
        .send(
            &Message {
                kind: Kind::Close,
                fingerprint,
                seq: 1,
                blobs: vec![],
            }
            .to_bytes(),
        )
        .unwrap();
    assert_eq!(server.join().unwrap(), 7);
}

#[test]
fn a_plant_sees_a_refusal_as_the_clouds_reason() {
    let system = Unicycle::default();
    let plan = plan(&system, true);
    let (plant_end, mut cloud_end) = InProcess::pair(1 << 28);
    let server = thread::spawn(move || {
        let _ = cloud_end.recv().unwrap();
        let no = Message::refused(0, 0, &SessionError::UnknownSystem("unicycle".into()));
        cloud_end.send(&no.to_bytes()).unwrap();
    });
    let mut p = plant(&plan);
    match Remote::open(&system, &plan, &mut p, Framed(plant_end), |_| {}) {
        Err(SessionError::Refused(why)) => assert!(why.contains("not served"), "{why}"),
        Err(e) => panic!("expected a refusal, got {e}"),
        Ok(_) => panic!("expected a refusal, got a session"),
    }
    server.join().unwrap();
}
