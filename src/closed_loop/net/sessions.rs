//! The cloud's session table: one entry per open plant session.
//!
//! An entry holds the service's state (evaluation keys, encrypted gains),
//! the plan fingerprint the session was opened with and the last sequence
//! number, each entry behind its own lock so that sessions are served in
//! parallel and one session's requests in order. Removing an entry frees its
//! state as soon as no worker is using it.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

/// One open session.
#[derive(Debug)]
pub(super) struct Entry<S> {
    /// The service's state.
    pub state: S,
    /// Fingerprint of the session's plan.
    pub fingerprint: u64,
    /// Highest sequence number accepted (the setup's, then each request's).
    pub last_seq: u64,
    /// When the last request arrived.
    pub last_seen: Instant,
}

/// A shared handle on one entry.
pub(super) type Slot<S> = Arc<Mutex<Entry<S>>>;

/// The table is full.
#[derive(Debug, Clone, Copy)]
pub(super) struct Full;

/// All open sessions, by id.
#[derive(Debug)]
pub(super) struct Table<S> {
    map: Mutex<HashMap<u64, Slot<S>>>,
    max: usize,
}

/// Lock, recovering from a panic in another holder: the table's invariants
/// hold between any two statements, so a poisoned map is still consistent.
pub(super) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// A fresh, unpredictable session id (never 0, which means "none").
fn fresh_id() -> u64 {
    let mut bytes = [0u8; 8];
    loop {
        // Entropy failure is not expected on any supported OS; a time-based
        // id still keeps ids distinct, only not unpredictable.
        if getrandom::fill(&mut bytes).is_err() {
            let nanos = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64);
            bytes = nanos.to_le_bytes();
        }
        let id = u64::from_le_bytes(bytes);
        if id != 0 {
            return id;
        }
    }
}

impl<S> Table<S> {
    /// An empty table holding at most `max` sessions.
    pub fn new(max: usize) -> Table<S> {
        Table {
            map: Mutex::new(HashMap::new()),
            max,
        }
    }

    /// Whether a new session would fit now (checked before an expensive
    /// setup; [`Table::insert`] checks again).
    pub fn has_room(&self) -> bool {
        lock(&self.map).len() < self.max
    }

    /// Add a session; returns its new id.
    pub fn insert(&self, state: S, fingerprint: u64, seq: u64) -> Result<u64, Full> {
        let mut map = lock(&self.map);
        if map.len() >= self.max {
            return Err(Full);
        }
        let mut id = fresh_id();
        while map.contains_key(&id) {
            id = fresh_id();
        }
        let entry = Entry {
            state,
            fingerprint,
            last_seq: seq,
            last_seen: Instant::now(),
        };
        map.insert(id, Arc::new(Mutex::new(entry)));
        Ok(id)
    }

    /// The session `id`, if open.
    pub fn get(&self, id: u64) -> Option<Slot<S>> {
        lock(&self.map).get(&id).cloned()
    }

    /// Remove the session `id`; whether it was open.
    pub fn remove(&self, id: u64) -> bool {
        lock(&self.map).remove(&id).is_some()
    }

    /// Remove the sessions idle for longer than `idle` (those a worker is
    /// serving right now are not idle); returns their ids.
    pub fn expire(&self, idle: Duration) -> Vec<u64> {
        let now = Instant::now();
        let mut map = lock(&self.map);
        let stale: Vec<u64> = map
            .iter()
            .filter(|(_, slot)| {
                slot.try_lock()
                    .is_ok_and(|e| now.saturating_duration_since(e.last_seen) > idle)
            })
            .map(|(id, _)| *id)
            .collect();
        for id in &stale {
            map.remove(id);
        }
        stale
    }

    /// Open sessions.
    pub fn len(&self) -> usize {
        lock(&self.map).len()
    }
}
