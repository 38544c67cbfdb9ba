//! `flatcrypt router --listen tcp/HOST:PORT`: a Zenoh router that plants
//! and clouds on different machines both connect to, until SIGINT or
//! SIGTERM.

use super::link::{LinkArgs, endpoint};
use crate::closed_loop::net::Router;

/// Options of `flatcrypt router`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Where plants and clouds connect (repeatable).
    #[arg(long, value_parser = endpoint, required = true)]
    pub listen: Vec<String>,
    /// Other routers to join (repeatable).
    #[arg(long, value_parser = endpoint)]
    pub connect: Vec<String>,
    /// Mutual TLS (the cloud name is not used by a router).
    #[command(flatten)]
    pub link: LinkArgs,
}

pub(super) fn run(a: Args) -> Result<(), Box<dyn std::error::Error>> {
    let (stop, stopped) = std::sync::mpsc::channel();
    ctrlc::set_handler(move || {
        let _ = stop.send(());
    })?;
    let router = Router::start(&a.link.config(a.listen.clone(), a.connect.clone()))?;
    eprintln!("router: listening on {}", a.listen.join(", "));
    let _ = stopped.recv();
    eprintln!("router: stopping");
    drop(router);
    Ok(())
}
