//! The key expressions a cloud answers on, all under `flatcrypt/<cloud>/`.
//!
//! | key expression | request | reply |
//! |---|---|---|
//! | `flatcrypt/<cloud>/setup` | [`Kind::Setup`](super::message::Kind::Setup) | the new session's id in the header |
//! | `flatcrypt/<cloud>/session/<id>/step` | [`Kind::Step`](super::message::Kind::Step) | the downlink body |
//! | `flatcrypt/<cloud>/session/<id>/close` | [`Kind::Close`](super::message::Kind::Close) | empty |
//!
//! `<cloud>` names one cloud (several can share a router), `<id>` is the
//! session id as 16 lower-case hex digits. The key is redundant with the
//! header on purpose: routers and access-control rules see the key, the
//! cloud checks that both agree.

use super::message::Kind;

/// Root of every flatcrypt key expression.
pub const ROOT: &str = "flatcrypt";

/// Why a cloud name cannot appear in a key expression.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "cloud name {0:?} must be 1 to 64 characters among A–Z, a–z, 0–9, '-' and '_' (it becomes one key-expression chunk)"
)]
pub struct CloudNameError(pub String);

/// Check a cloud name: one key-expression chunk without wildcards.
pub fn check_cloud_name(name: &str) -> Result<(), CloudNameError> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    if ok {
        Ok(())
    } else {
        Err(CloudNameError(name.to_string()))
    }
}

/// What one key expression addresses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Route {
    /// Open a session.
    Setup,
    /// One sample of a session.
    Step(u64),
    /// Close a session.
    Close(u64),
}

impl Route {
    /// The request kind this route carries.
    pub fn kind(self) -> Kind {
        match self {
            Route::Setup => Kind::Setup,
            Route::Step(_) => Kind::Step,
            Route::Close(_) => Kind::Close,
        }
    }

    /// The key expression of this route on `cloud`.
    pub fn key(self, cloud: &str) -> String {
        match self {
            Route::Setup => format!("{ROOT}/{cloud}/setup"),
            Route::Step(id) => format!("{ROOT}/{cloud}/session/{id:016x}/step"),
            Route::Close(id) => format!("{ROOT}/{cloud}/session/{id:016x}/close"),
        }
    }

    /// Read a key expression of `cloud`; `None` for anything else.
    pub fn parse(cloud: &str, key: &str) -> Option<Route> {
        let rest = key.strip_prefix(ROOT)?.strip_prefix('/')?;
        let rest = rest.strip_prefix(cloud)?.strip_prefix('/')?;
        if rest == "setup" {
            return Some(Route::Setup);
        }
        let rest = rest.strip_prefix("session/")?;
        let (id, action) = rest.split_once('/')?;
        if id.len() != 16 || !id.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f')) {
            return None;
        }
        let id = u64::from_str_radix(id, 16).ok()?;
        match action {
            "step" => Some(Route::Step(id)),
            "close" => Some(Route::Close(id)),
            _ => None,
        }
    }
}

/// The key expression a cloud declares its queryable on.
pub fn cloud_queryable(cloud: &str) -> String {
    format!("{ROOT}/{cloud}/**")
}
