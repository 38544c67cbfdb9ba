//! The authenticated link: mutual TLS with a CA and certificates made at
//! test time. A plant without a certificate of the cloud's CA gets no session.
#![cfg(feature = "net")]

mod net_support;

use flatcrypt::closed_loop::net::{Client, ClientConfig, NetError, TlsFiles};
use net_support::tls::{Ca, TempDir};
use net_support::*;
use std::path::Path;
use std::time::Duration;
use zenoh::Wait;

fn tls_client(endpoint: &str, files: TlsFiles) -> ClientConfig {
    let mut c = client_config(endpoint);
    c.link.tls = Some(files);
    c.link.connect_timeout = Duration::from_secs(2);
    c
}

/// Either the link is refused, or the cloud is unreachable through it.
fn assert_no_session(connected: Result<Client, NetError>) {
    match connected {
        Err(e) => assert!(matches!(e, NetError::Zenoh { .. }), "{e}"),
        Ok(mut c) => {
            let e = c.setup(7, &0u64.to_le_bytes()).unwrap_err();
            assert!(e.is_transient(), "{e}");
        }
    }
}

#[test]
fn only_plants_with_a_certificate_of_the_cloud_ca_get_a_session() {
    let dir = TempDir::new("net-tls");
    let ca = Ca::new(&dir.0, "flatcrypt-test-ca");
    let rogue_ca = Ca::new(&dir.0, "rogue-ca");
    let endpoint = format!("tls/127.0.0.1:{}", free_port());
    let mut config = server_config(&endpoint);
    config.link.tls = Some(ca.leaf(&dir.0, "cloud"));
    let (server, _) = start(config, Sum::default());

    // A plant with a certificate of the cloud's CA.
    let mut plant = Client::connect(tls_client(&endpoint, ca.leaf(&dir.0, "plant"))).unwrap();
    plant.setup(7, &5u64.to_le_bytes()).unwrap();
    assert_eq!(total(&plant.step(&vec![1; 300_000]).unwrap().body), 300_005);

    // A certificate from another CA, trusting the cloud's CA: refused.
    let mut rogue = rogue_ca.leaf(&dir.0, "rogue");
    rogue.ca = ca.cert.clone();
    assert_no_session(Client::connect(tls_client(&endpoint, rogue)));

    // TLS without any client certificate (a hand-made Zenoh peer): no session.
    let mut bare = zenoh::Config::default();
    let ca_path = serde_json::to_string(&ca.cert).unwrap();
    for (k, v) in [
        ("mode", "\"peer\"".to_string()),
        ("connect/endpoints", format!("[\"{endpoint}\"]")),
        ("connect/timeout_ms", "1000".into()),
        ("connect/exit_on_failure", "true".into()),
        ("listen/endpoints", "[]".into()),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "false".into()),
        ("transport/link/tls/root_ca_certificate", ca_path),
    ] {
        bare.insert_json5(k, &v).unwrap();
    }
    assert!(
        zenoh::open(bare).wait().is_err(),
        "a peer without a client certificate is refused"
    );

    // Plain TCP to the TLS port: refused too.
    let mut plain = client_config(&format!("tcp/{}", endpoint.trim_start_matches("tls/")));
    plain.link.connect_timeout = Duration::from_secs(1);
    assert_no_session(Client::connect(plain));

    // The authenticated plant was never disturbed, and no other session exists.
    assert_eq!(total(&plant.step(&[1]).unwrap().body), 300_006);
    assert_eq!(server.stats().opened, 1);
}

/// The certificates `docs/make-certs.sh` makes (the commands of
/// `docs/deployment.md`) work for the link. Needs `openssl` and `sh`.
#[test]
fn the_documented_openssl_certificates_work() {
    let have_openssl = std::process::Command::new("openssl")
        .arg("version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !have_openssl {
        eprintln!("skipped: no openssl on PATH");
        return;
    }
    let dir = TempDir::new("net-certs");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/make-certs.sh");
    let made = std::process::Command::new("sh")
        .arg(&script)
        .arg(&dir.0)
        .arg("IP:127.0.0.1,DNS:localhost")
        .arg("plant-1")
        .output()
        .unwrap();
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let files = |name: &str| TlsFiles {
        cert: dir.0.join(format!("{name}.crt")),
        key: dir.0.join(format!("{name}.key")),
        ca: dir.0.join("ca.pem"),
    };
    let endpoint = format!("tls/127.0.0.1:{}", free_port());
    let mut config = server_config(&endpoint);
    config.link.tls = Some(files("cloud"));
    let (_server, _) = start(config, Sum::default());
    let mut plant = Client::connect(tls_client(&endpoint, files("plant-1"))).unwrap();
    plant.setup(7, &1u64.to_le_bytes()).unwrap();
    assert_eq!(total(&plant.step(&[2]).unwrap().body), 3);
}
