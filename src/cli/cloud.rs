//! `flatcrypt cloud --listen tcp/HOST:PORT`: serves plant sessions until
//! SIGINT or SIGTERM, with evaluation keys only.

use super::endpoint::{Endpoint, parse};
use crate::closed_loop::session::serve;
use crate::closed_loop::transport::{DEFAULT_MAX_FRAME, Tcp};
use std::net::TcpListener;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::Duration;

/// Options of `flatcrypt cloud`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Where plants connect, e.g. tcp/127.0.0.1:7447.
    #[arg(long, value_parser = parse)]
    pub listen: Endpoint,
    /// Sessions served at once (one worker each; further plants wait to be
    /// accepted), and the size of the pool their operations' independent
    /// work (RNS limbs, ciphertext parts) runs on.
    #[arg(long, default_value_t = crate::math::par::cores())]
    pub threads: usize,
    /// A session whose plant sends nothing for this long (seconds) is freed.
    #[arg(long, default_value_t = 30.0)]
    pub idle_timeout: f64,
}

pub(super) fn run(a: Args) -> Result<(), Box<dyn std::error::Error>> {
    crate::math::par::set_threads(a.threads)?;
    let listener = TcpListener::bind(a.listen.0)?;
    listener.set_nonblocking(true)?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))?;
    let idle = Duration::try_from_secs_f64(a.idle_timeout)
        .map_err(|_| format!("--idle-timeout {}: not a duration", a.idle_timeout))?;
    let active = Arc::new(AtomicUsize::new(0));
    let ids = AtomicU64::new(0);
    eprintln!(
        "cloud: listening on tcp/{} ({} workers)",
        listener.local_addr()?,
        a.threads
    );
    while !stop.load(Ordering::SeqCst) {
        if active.load(Ordering::SeqCst) >= a.threads.max(1) {
            std::thread::sleep(Duration::from_millis(5));
            continue;
        }
        let (stream, peer) = match listener.accept() {
            Ok(s) => s,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
            Err(e) => {
                eprintln!("cloud: accept failed: {e}");
                continue;
            }
        };
        let id = ids.fetch_add(1, Ordering::SeqCst);
        let link = stream
            .set_nonblocking(false)
            .map_err(Into::into)
            .and_then(|()| Tcp::from_stream(stream, DEFAULT_MAX_FRAME))
            .and_then(|t| t.set_read_timeout(Some(idle)).map(|()| t));
        let link = match link {
            Ok(l) => l,
            Err(e) => {
                eprintln!("session {id} from {peer}: {e}");
                continue;
            }
        };
        active.fetch_add(1, Ordering::SeqCst);
        let active = active.clone();
        eprintln!("session {id} from {peer}: connected");
        std::thread::spawn(move || {
            let s = serve(link, |line| eprintln!("session {id}: {line}"));
            let how = if s.closed {
                "closed by the plant"
            } else {
                "link ended"
            };
            eprintln!(
                "session {id} ({}): {how} after {} samples, {} refused; freed",
                if s.system.is_empty() {
                    "no setup"
                } else {
                    &s.system
                },
                s.samples,
                s.refused
            );
            active.fetch_sub(1, Ordering::SeqCst);
        });
    }
    eprintln!(
        "cloud: stopping ({} sessions active)",
        active.load(Ordering::SeqCst)
    );
    Ok(())
}
