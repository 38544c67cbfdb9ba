//! Loopback round trips of a ciphertext-sized exchange (300 kB up, 250 kB
//! down), the shape of one encrypted sample: the flatcrypt session layer
//! over Zenoh queries (plain TCP and mutual TLS), and, for the choice of
//! query/reply, a raw Zenoh publish/subscribe ping-pong of the same sizes.
//!
//! `cargo bench --bench net` prints p50, p99 and mean per variant.

use flatcrypt::closed_loop::net::{
    Client, ClientConfig, CloudService, LinkConfig, Server, ServerConfig, TlsFiles,
};
use std::convert::Infallible;
use std::net::TcpListener;
use std::path::Path;
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::qos::CongestionControl;

const UP: usize = 300_000;
const DOWN: usize = 250_000;
const WARMUP: usize = 20;
const ROUNDS: usize = 300;

/// Replies with `DOWN` bytes to anything.
struct Fixed;

impl CloudService for Fixed {
    type Session = ();
    type Error = Infallible;
    fn setup(&self, _: u64, _: &[u8]) -> Result<((), Vec<u8>), Infallible> {
        Ok(((), Vec::new()))
    }
    fn step(&self, _: &mut (), _: &[u8]) -> Result<Vec<u8>, Infallible> {
        Ok(vec![7; DOWN])
    }
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn report(name: &str, mut rtts: Vec<Duration>) {
    rtts.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let at = |q: f64| ms(rtts[((rtts.len() - 1) as f64 * q).round() as usize]);
    let mean = rtts.iter().map(|&d| ms(d)).sum::<f64>() / rtts.len() as f64;
    println!(
        "{name:<40} p50 {:>6.2} ms   p99 {:>6.2} ms   mean {mean:>6.2} ms   ({} rounds)",
        at(0.5),
        at(0.99),
        rtts.len()
    );
}

fn session_layer(name: &str, endpoint: String, tls: Option<(TlsFiles, TlsFiles)>) {
    let mut link = LinkConfig::listen(vec![endpoint.clone()]);
    let (server_tls, client_tls) = match tls {
        Some((s, c)) => (Some(s), Some(c)),
        None => (None, None),
    };
    link.tls = server_tls;
    let mut sc = ServerConfig::new(link.clone());
    sc.threads = 1;
    let server = Server::start(sc, Fixed, |_| {}).unwrap();
    let link = LinkConfig {
        tls: client_tls,
        ..LinkConfig::connect(vec![endpoint])
    };
    let mut client = Client::connect(ClientConfig::new(link)).unwrap();
    client.setup(1, &[]).unwrap();
    let up = vec![1u8; UP];
    let mut rtts = Vec::with_capacity(ROUNDS);
    let mut failures = Vec::new();
    for i in 0..WARMUP + ROUNDS {
        let t = Instant::now();
        match client.step(&up) {
            Ok(reply) => {
                assert_eq!(reply.body.len(), DOWN);
                if i >= WARMUP {
                    rtts.push(reply.rtt);
                }
            }
            Err(e) if e.is_transient() => {
                failures.push(format!("round {i} after {:?}: {e}", t.elapsed()))
            }
            Err(e) => panic!("{e}"),
        }
    }
    for f in &failures {
        println!("  transient failure: {f}");
    }
    client.close().unwrap();
    drop(server);
    report(name, rtts);
}

fn peer(listen: &[String], connect: &[String]) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    let list = |v: &[String]| serde_json::to_string(v).unwrap();
    for (k, v) in [
        ("mode", "\"peer\"".to_string()),
        ("listen/endpoints", list(listen)),
        ("connect/endpoints", list(connect)),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "false".into()),
    ] {
        c.insert_json5(k, &v).unwrap();
    }
    zenoh::open(c).wait().unwrap()
}

fn pub_sub() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let cloud = peer(std::slice::from_ref(&endpoint), &[]);
    let plant = peer(&[], &[endpoint]);
    let up_sub = cloud
        .declare_subscriber("flatcrypt/bench/up")
        .wait()
        .unwrap();
    let down_pub = cloud
        .declare_publisher("flatcrypt/bench/down")
        .congestion_control(CongestionControl::Block)
        .wait()
        .unwrap();
    let echo = std::thread::spawn(move || {
        let reply = vec![7u8; DOWN];
        while let Ok(sample) = up_sub.recv() {
            if sample.payload().is_empty() {
                return;
            }
            down_pub.put(reply.clone()).wait().unwrap();
        }
    });
    let down_sub = plant
        .declare_subscriber("flatcrypt/bench/down")
        .wait()
        .unwrap();
    let up_pub = plant
        .declare_publisher("flatcrypt/bench/up")
        .congestion_control(CongestionControl::Block)
        .wait()
        .unwrap();
    // Wait until both subscriptions are known on the other side.
    std::thread::sleep(Duration::from_millis(500));
    let up = vec![1u8; UP];
    let mut rtts = Vec::with_capacity(ROUNDS);
    for i in 0..WARMUP + ROUNDS {
        let t = Instant::now();
        up_pub.put(up.clone()).wait().unwrap();
        let sample = down_sub
            .recv_timeout(Duration::from_secs(5))
            .unwrap()
            .unwrap();
        assert_eq!(sample.payload().len(), DOWN);
        if i >= WARMUP {
            rtts.push(t.elapsed());
        }
    }
    up_pub.put(Vec::<u8>::new()).wait().unwrap();
    echo.join().unwrap();
    report("pub/sub ping-pong (raw zenoh, tcp)", rtts);
}

/// CA, cloud and plant certificates in `dir`.
fn certificates(dir: &Path) -> (TlsFiles, TlsFiles) {
    use rcgen::{BasicConstraints, CertificateParams, IsCa, Issuer, KeyPair};
    let mut ca = CertificateParams::new(Vec::<String>::new()).unwrap();
    ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    let ca_key = KeyPair::generate().unwrap();
    let ca_path = dir.join("ca.pem");
    std::fs::write(&ca_path, ca.self_signed(&ca_key).unwrap().pem()).unwrap();
    let issuer = Issuer::new(ca, ca_key);
    let leaf = |name: &str| {
        let params = CertificateParams::new(vec!["127.0.0.1".to_string()]).unwrap();
        let key = KeyPair::generate().unwrap();
        let cert = params.signed_by(&key, &issuer).unwrap();
        let files = TlsFiles {
            cert: dir.join(format!("{name}.crt")),
            key: dir.join(format!("{name}.key")),
            ca: ca_path.clone(),
        };
        std::fs::write(&files.cert, cert.pem()).unwrap();
        std::fs::write(&files.key, key.serialize_pem()).unwrap();
        files
    };
    (leaf("cloud"), leaf("plant"))
}

fn main() {
    // `cargo test --benches` runs benches with `--bench` absent: skip there.
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    println!("{UP} B up, {DOWN} B down, loopback, {WARMUP} warm-up rounds");
    session_layer(
        "query (flatcrypt session, tcp)",
        format!("tcp/127.0.0.1:{}", free_port()),
        None,
    );
    let dir = std::env::temp_dir().join(format!("flatcrypt-bench-net-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    session_layer(
        "query (flatcrypt session, mutual tls)",
        format!("tls/127.0.0.1:{}", free_port()),
        Some(certificates(&dir)),
    );
    std::fs::remove_dir_all(&dir).unwrap();
    pub_sub();
}
