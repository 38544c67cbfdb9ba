//! `flatcrypt cloud --listen tcp/HOST:PORT`: serves plant sessions on the
//! Zenoh link until SIGINT or SIGTERM, with evaluation keys only.

use super::link::{LinkArgs, endpoint, seconds};
use crate::closed_loop::net::{Server, ServerConfig, ServerEvent};
use crate::closed_loop::session::BuiltinCloud;
use std::time::Duration;

/// Options of `flatcrypt cloud`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Where plants connect, e.g. tcp/127.0.0.1:7447 (repeatable).
    #[arg(long, value_parser = endpoint, required_unless_present = "connect")]
    pub listen: Vec<String>,
    /// A Zenoh router to serve through instead (or as well), e.g.
    /// tcp/10.0.0.1:7447 (repeatable).
    #[arg(long, value_parser = endpoint)]
    pub connect: Vec<String>,
    /// Mutual TLS and the cloud's name.
    #[command(flatten)]
    pub link: LinkArgs,
    /// Requests served at once (one worker each), and the size of the pool
    /// their operations' independent work (RNS limbs, ciphertext parts)
    /// runs on.
    #[arg(long, default_value_t = crate::math::par::cores())]
    pub threads: usize,
    /// A session whose plant sends nothing for this many seconds is freed.
    #[arg(long, default_value = "30", value_parser = seconds)]
    pub idle_timeout: Duration,
    /// Sessions held at once; further setups are refused as busy.
    #[arg(long, default_value_t = 64)]
    pub max_sessions: usize,
}

fn log(event: &ServerEvent) {
    match event {
        ServerEvent::Opened {
            session,
            fingerprint,
        } => eprintln!("session {session:016x}: opened (plan {fingerprint:016x})"),
        ServerEvent::Closed { session } => {
            eprintln!("session {session:016x}: closed by its plant; freed")
        }
        ServerEvent::Expired { session } => {
            eprintln!("session {session:016x}: plant silent past the idle timeout; freed")
        }
        ServerEvent::Rejected {
            code,
            session,
            reason,
        } => match session {
            Some(s) => eprintln!("session {s:016x}: refused ({code:?}): {reason}"),
            None => eprintln!("request refused ({code:?}): {reason}"),
        },
    }
}

pub(super) fn run(a: Args) -> Result<(), Box<dyn std::error::Error>> {
    crate::math::par::set_threads(a.threads)?;
    let (stop, stopped) = std::sync::mpsc::channel();
    ctrlc::set_handler(move || {
        let _ = stop.send(());
    })?;
    let config = ServerConfig {
        threads: a.threads.max(1),
        idle_timeout: a.idle_timeout,
        max_sessions: a.max_sessions,
        ..ServerConfig::new(a.link.config(a.listen.clone(), a.connect.clone()))
    };
    let server = Server::start(config, BuiltinCloud, log)?;
    eprintln!(
        "cloud {:?}: serving on {} ({} workers, {})",
        a.link.cloud,
        a.listen
            .iter()
            .chain(&a.connect)
            .cloned()
            .collect::<Vec<_>>()
            .join(", "),
        a.threads,
        if a.link.tls_cert.is_some() {
            "mutual TLS"
        } else {
            "plain TCP"
        }
    );
    let _ = stopped.recv();
    let s = server.stats();
    eprintln!(
        "cloud: stopping; {} sessions open, {} opened, {} closed, {} expired, {} samples served, {} requests refused",
        s.open_sessions,
        s.opened,
        s.closed,
        s.expired,
        s.steps,
        s.rejected.total()
    );
    server.shutdown();
    Ok(())
}
