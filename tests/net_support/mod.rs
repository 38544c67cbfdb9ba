//! Shared fixtures for the network tests: free loopback ports, a toy cloud
//! service, and servers/clients with short timeouts.
#![allow(dead_code)]

pub mod programs;
pub mod tls;

use flatcrypt::closed_loop::net::{
    Client, ClientConfig, CloudService, LinkConfig, Server, ServerConfig, ServerEvent,
};
use std::net::TcpListener;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A port the OS just handed out on 127.0.0.1 (bound, read, released).
pub fn free_port() -> u16 {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

/// A plain-TCP loopback endpoint on a free port.
pub fn tcp_endpoint() -> String {
    format!("tcp/127.0.0.1:{}", free_port())
}

/// Counts live session states, to show that freeing a session frees them.
#[derive(Debug)]
pub struct Live(pub Arc<AtomicUsize>);

impl Drop for Live {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// A toy cloud: setup takes a little-endian u64 start value, each step adds
/// the sum of its body's bytes and replies with the running total (8 bytes)
/// followed by `pad` zero bytes (to make ciphertext-sized replies). A step
/// body starting with 0xFF makes it refuse, 0xFE makes it panic, 0xFD makes
/// it take 300 ms.
#[derive(Debug, Clone, Default)]
pub struct Sum {
    pub live: Arc<AtomicUsize>,
    pub pad: usize,
}

/// The toy service's refusals.
#[derive(Debug, thiserror::Error)]
pub enum SumError {
    #[error("setup body must be 8 bytes, got {0}")]
    Setup(usize),
    #[error("step refused on request")]
    Refused,
}

impl CloudService for Sum {
    type Session = (u64, Live);
    type Error = SumError;

    fn setup(&self, _fingerprint: u64, body: &[u8]) -> Result<(Self::Session, Vec<u8>), SumError> {
        let start: [u8; 8] = body.try_into().map_err(|_| SumError::Setup(body.len()))?;
        self.live.fetch_add(1, Ordering::SeqCst);
        let live = Live(self.live.clone());
        Ok(((u64::from_le_bytes(start), live), b"ready".to_vec()))
    }

    fn step(&self, session: &mut Self::Session, body: &[u8]) -> Result<Vec<u8>, SumError> {
        match body.first() {
            Some(0xFF) => return Err(SumError::Refused),
            Some(0xFE) => panic!("toy service asked to panic"),
            Some(0xFD) => std::thread::sleep(Duration::from_millis(300)),
            _ => {}
        }
        session.0 += body.iter().map(|&b| b as u64).sum::<u64>();
        let mut out = session.0.to_le_bytes().to_vec();
        out.resize(8 + self.pad, 0);
        Ok(out)
    }
}

/// The running total in a reply of [`Sum`].
pub fn total(reply: &[u8]) -> u64 {
    u64::from_le_bytes(reply[..8].try_into().unwrap())
}

/// Server settings for tests: two workers, short idle timeout.
pub fn server_config(endpoint: &str) -> ServerConfig {
    let mut c = ServerConfig::new(LinkConfig::listen(vec![endpoint.to_string()]));
    c.threads = 2;
    c.idle_timeout = Duration::from_secs(5);
    c.link.connect_timeout = Duration::from_secs(3);
    c
}

/// Client settings for tests: short timeouts.
pub fn client_config(endpoint: &str) -> ClientConfig {
    let mut c = ClientConfig::new(LinkConfig::connect(vec![endpoint.to_string()]));
    c.link.connect_timeout = Duration::from_secs(3);
    c.request_timeout = Duration::from_secs(3);
    c.setup_timeout = Duration::from_secs(5);
    c
}

/// Every event a server reported, for assertions.
pub type Events = Arc<Mutex<Vec<ServerEvent>>>;

/// Start a [`Sum`] server with a recorded event log.
pub fn start(config: ServerConfig, service: Sum) -> (Server<Sum>, Events) {
    let events: Events = Arc::default();
    let log = events.clone();
    let server = Server::start(config, service, move |e| {
        log.lock().unwrap().push(e.clone())
    })
    .expect("server starts");
    (server, events)
}

/// Connect and open a session starting at `start`.
pub fn open(endpoint: &str, start: u64) -> Client {
    let mut client = Client::connect(client_config(endpoint)).expect("client connects");
    let reply = client.setup(7, &start.to_le_bytes()).expect("setup");
    assert_eq!(reply.body, b"ready");
    client
}

/// Poll `cond` every 20 ms until it holds or `within` passes.
pub fn eventually(within: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let end = Instant::now() + within;
    loop {
        if cond() {
            return true;
        }
        if Instant::now() > end {
            return false;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}
