//! The link options both network programs take: endpoints, mutual TLS and
//! the cloud's name, turned into the library's [`LinkConfig`].

use crate::closed_loop::net::config::DEFAULT_CLOUD;
use crate::closed_loop::net::{LinkConfig, TlsFiles};
use std::path::PathBuf;
use std::time::Duration;

/// Checks a Zenoh endpoint as the programs take them: `tcp/HOST:PORT` or
/// `tls/HOST:PORT` (a clap value parser: a bad endpoint is a usage error).
pub fn endpoint(s: &str) -> Result<String, String> {
    let Some((proto, addr)) = s.split_once('/') else {
        return Err(format!("{s:?}: expected tcp/HOST:PORT or tls/HOST:PORT"));
    };
    if proto != "tcp" && proto != "tls" {
        return Err(format!("{s:?}: protocol {proto:?}; expected tcp or tls"));
    }
    match addr.rsplit_once(':') {
        Some((host, port)) if !host.is_empty() && port.parse::<u16>().is_ok() => Ok(s.to_string()),
        _ => Err(format!("{s:?}: expected {proto}/HOST:PORT")),
    }
}

/// Seconds as a positive duration (a clap value parser).
pub fn seconds(s: &str) -> Result<Duration, String> {
    let x: f64 = s.parse().map_err(|e| format!("{s:?}: {e}"))?;
    match Duration::try_from_secs_f64(x) {
        Ok(d) if !d.is_zero() => Ok(d),
        _ => Err(format!("{s:?}: expected a positive number of seconds")),
    }
}

/// Mutual TLS and the cloud's name.
#[derive(Debug, Clone, clap::Args)]
pub struct LinkArgs {
    /// This side's certificate (PEM), signed by --tls-ca: the link is then
    /// mutually authenticated and endpoints must be tls/HOST:PORT.
    #[arg(long, requires_all = ["tls_key", "tls_ca"])]
    pub tls_cert: Option<PathBuf>,
    /// This side's private key (PEM).
    #[arg(long, requires_all = ["tls_cert", "tls_ca"])]
    pub tls_key: Option<PathBuf>,
    /// The CA certificate (PEM) that signed every peer allowed in.
    #[arg(long, requires_all = ["tls_cert", "tls_key"])]
    pub tls_ca: Option<PathBuf>,
    /// The cloud's name in key expressions (`flatcrypt/<cloud>/…`), so that
    /// several clouds can share a router.
    #[arg(long, default_value = DEFAULT_CLOUD)]
    pub cloud: String,
    /// Give up opening the link after this many seconds.
    #[arg(long, default_value = "5", value_parser = seconds)]
    pub connect_timeout: Duration,
}

impl LinkArgs {
    /// The link listening on `listen` and connecting to `connect`.
    pub fn config(&self, listen: Vec<String>, connect: Vec<String>) -> LinkConfig {
        let tls = match (&self.tls_cert, &self.tls_key, &self.tls_ca) {
            (Some(cert), Some(key), Some(ca)) => Some(TlsFiles {
                cert: cert.clone(),
                key: key.clone(),
                ca: ca.clone(),
            }),
            _ => None,
        };
        LinkConfig {
            cloud: self.cloud.clone(),
            listen,
            connect,
            tls,
            connect_timeout: self.connect_timeout,
            ..LinkConfig::listen(Vec::new())
        }
    }
}
