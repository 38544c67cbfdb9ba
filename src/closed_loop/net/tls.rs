//! Mutual TLS: the three files each side of an authenticated link holds.
//!
//! Both the cloud and every plant present a certificate signed by one CA and
//! accept only peers whose certificate that CA signed, so a plant without a
//! valid certificate never gets a Zenoh session, let alone a flatcrypt one.
//! `docs/deployment.md` shows how to make the CA and the certificates.

use std::path::{Path, PathBuf};

/// The `--tls-cert`, `--tls-key` and `--tls-ca` files (PEM).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TlsFiles {
    /// This side's certificate chain, signed by the CA. The cloud's must
    /// name the host or IP address the plants connect to.
    pub cert: PathBuf,
    /// This side's private key (keep it readable by its owner only).
    pub key: PathBuf,
    /// The CA certificate that signed every allowed peer.
    pub ca: PathBuf,
}

/// Why a TLS file cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TlsError {
    /// The file is missing or unreadable.
    #[error("TLS {what} file {path}: {reason}")]
    Unreadable {
        /// Which of the three files.
        what: &'static str,
        /// Its path.
        path: PathBuf,
        /// The I/O error, as text.
        reason: String,
    },
    /// The file holds no PEM block.
    #[error("TLS {what} file {path} is not PEM (no '-----BEGIN' line)")]
    NotPem {
        /// Which of the three files.
        what: &'static str,
        /// Its path.
        path: PathBuf,
    },
    /// A path is not valid UTF-8 (Zenoh's configuration takes strings).
    #[error("TLS {what} path {path} is not valid UTF-8")]
    NonUtf8Path {
        /// Which of the three files.
        what: &'static str,
        /// Its path.
        path: PathBuf,
    },
}

impl TlsFiles {
    /// Check up front that the three files are readable PEM, so a typo is a
    /// clear error at start-up instead of a refused handshake later.
    pub fn check(&self) -> Result<(), TlsError> {
        for (what, path) in self.named() {
            let text = std::fs::read(path).map_err(|e| TlsError::Unreadable {
                what,
                path: path.to_path_buf(),
                reason: e.to_string(),
            })?;
            if !text.windows(11).any(|w| w == b"-----BEGIN ") {
                return Err(TlsError::NotPem {
                    what,
                    path: path.to_path_buf(),
                });
            }
            if path.to_str().is_none() {
                return Err(TlsError::NonUtf8Path {
                    what,
                    path: path.to_path_buf(),
                });
            }
        }
        Ok(())
    }

    fn named(&self) -> [(&'static str, &Path); 3] {
        [
            ("certificate", &self.cert),
            ("key", &self.key),
            ("CA", &self.ca),
        ]
    }

    /// The `transport/link/tls` section of a Zenoh configuration: the same
    /// certificate for both roles (a peer may listen and connect), client
    /// certificates required, server names verified.
    pub(super) fn zenoh_section(&self) -> serde_json::Value {
        let s = |p: &Path| p.to_string_lossy().into_owned();
        serde_json::json!({
            "root_ca_certificate": s(&self.ca),
            "listen_certificate": s(&self.cert),
            "listen_private_key": s(&self.key),
            "connect_certificate": s(&self.cert),
            "connect_private_key": s(&self.key),
            "enable_mtls": true,
            "verify_name_on_connect": true,
        })
    }
}
