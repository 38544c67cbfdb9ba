//! The cloud side: a Zenoh queryable serving many plant sessions at once.
//!
//! The server moves opaque bodies; what a setup or a step computes is a
//! [`CloudService`] plugged in by the caller. It answers every request on
//! `flatcrypt/<cloud>/**` (see [`keys`](super::keys)), with
//! [`Kind::Ok`] or with [`Kind::Error`] and an [`ErrorCode`]: anything that
//! does not decode, names no open session, carries the wrong fingerprint or
//! an old sequence number is refused and counted, and the other sessions go
//! on. A panic inside the service costs only the session it happened in.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use zenoh::Wait;
use zenoh::handlers::{FifoChannel, FifoChannelHandler};
use zenoh::query::{Query, Queryable};

use super::NetError;
use super::config::{Role, ServerConfig};
use super::keys::{Route, cloud_queryable};
use super::message::{
    DecodeError, ErrorCode, HEADER_BYTES, Header, Kind, decode, encode, encode_error,
};
use super::sessions::{Table, lock};

/// What a cloud computes; the server calls it from its worker threads.
pub trait CloudService: Send + Sync + 'static {
    /// Everything the cloud keeps for one plant (evaluation keys, encrypted
    /// gains): freed when the session closes or times out.
    type Session: Send + 'static;
    /// Why a body was refused; sent back to the plant as text.
    type Error: std::fmt::Display;

    /// Open a session from a setup body sent with plan `fingerprint`;
    /// returns the state and the reply body.
    fn setup(&self, fingerprint: u64, body: &[u8])
    -> Result<(Self::Session, Vec<u8>), Self::Error>;

    /// One request of an open session; returns the reply body.
    fn step(&self, session: &mut Self::Session, body: &[u8]) -> Result<Vec<u8>, Self::Error>;
}

/// Something that happened to a session, for the cloud's log (one line each).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ServerEvent {
    /// A plant opened a session.
    Opened {
        /// The new session's id.
        session: u64,
        /// Its plan's fingerprint.
        fingerprint: u64,
    },
    /// A plant closed its session.
    Closed {
        /// The session.
        session: u64,
    },
    /// A session was freed after its plant fell silent.
    Expired {
        /// The session.
        session: u64,
    },
    /// A request was refused.
    Rejected {
        /// Why, in one word.
        code: ErrorCode,
        /// The session the request named, if it decoded that far.
        session: Option<u64>,
        /// Why, in words.
        reason: String,
    },
}

/// Refused requests by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Rejections {
    /// Did not decode (garbage, truncated, bad magic or version).
    pub malformed: u64,
    /// Body larger than the bound.
    pub oversized: u64,
    /// Named no open session.
    pub unknown_session: u64,
    /// Wrong plan fingerprint.
    pub fingerprint: u64,
    /// Replayed or out-of-order sequence number.
    pub sequence: u64,
    /// Key expression and header disagree, or not a request.
    pub misrouted: u64,
    /// Session table full.
    pub busy: u64,
    /// Refused (or panicked on) by the service.
    pub service: u64,
}

impl Rejections {
    /// All refused requests.
    pub fn total(&self) -> u64 {
        self.malformed
            + self.oversized
            + self.unknown_session
            + self.fingerprint
            + self.sequence
            + self.misrouted
            + self.busy
            + self.service
    }
}

/// A snapshot of the server's counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServerStats {
    /// Sessions open now.
    pub open_sessions: usize,
    /// Sessions opened so far.
    pub opened: u64,
    /// Sessions closed by their plant.
    pub closed: u64,
    /// Sessions freed after the idle timeout.
    pub expired: u64,
    /// Steps served.
    pub steps: u64,
    /// Refused requests.
    pub rejected: Rejections,
}

#[derive(Debug, Default)]
struct Counters {
    opened: AtomicU64,
    closed: AtomicU64,
    expired: AtomicU64,
    steps: AtomicU64,
    rejected: [AtomicU64; 8],
}

fn slot(code: ErrorCode) -> usize {
    match code {
        ErrorCode::Malformed | ErrorCode::Unknown => 0,
        ErrorCode::Oversized => 1,
        ErrorCode::UnknownSession => 2,
        ErrorCode::Fingerprint => 3,
        ErrorCode::Sequence => 4,
        ErrorCode::Misrouted => 5,
        ErrorCode::Busy => 6,
        ErrorCode::Service => 7,
    }
}

type EventSink = Box<dyn Fn(&ServerEvent) + Send + Sync>;

/// A refused request: what to count and answer.
struct Refusal {
    code: ErrorCode,
    reason: String,
    echo: Option<Header>,
}

fn refuse(code: ErrorCode, echo: Option<Header>, reason: impl ToString) -> Refusal {
    Refusal {
        code,
        reason: reason.to_string(),
        echo,
    }
}

struct Inner<S: CloudService> {
    service: S,
    config: ServerConfig,
    table: Table<S::Session>,
    counters: Counters,
    on_event: EventSink,
    stop: AtomicBool,
}

/// A running cloud: a Zenoh session, its queryable and the worker pool.
/// Dropping it stops the workers and closes the Zenoh session.
pub struct Server<S: CloudService> {
    inner: Arc<Inner<S>>,
    threads: Vec<JoinHandle<()>>,
    queryable: Option<Queryable<FifoChannelHandler<Query>>>,
    zenoh: zenoh::Session,
}

impl<S: CloudService> std::fmt::Debug for Server<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server")
            .field("cloud", &self.inner.config.link.cloud)
            .field("stats", &self.stats())
            .finish_non_exhaustive()
    }
}

impl<S: CloudService> Server<S> {
    /// Listen on (or connect to a router at) the configured endpoints and serve `service` until dropped.
    /// `on_event` sees every session event (the `cloud` program logs them).
    pub fn start(
        config: ServerConfig,
        service: S,
        on_event: impl Fn(&ServerEvent) + Send + Sync + 'static,
    ) -> Result<Server<S>, NetError> {
        config.check()?;
        let zconfig = config.link.zenoh(
            Role::Peer {
                // A reconnecting plant may hold its old link (until its lease
                // ends) and its new one at the same time.
                max_transports: 2 * config.max_sessions,
            },
            Duration::from_secs(10),
        )?;
        let zenoh = zenoh::open(zconfig)
            .wait()
            .map_err(NetError::zenoh("open"))?;
        let queryable = zenoh
            .declare_queryable(cloud_queryable(&config.link.cloud))
            .with(FifoChannel::new(config.queue))
            .wait()
            .map_err(NetError::zenoh("declare queryable"))?;
        let inner = Arc::new(Inner {
            table: Table::new(config.max_sessions),
            service,
            counters: Counters::default(),
            on_event: Box::new(on_event),
            stop: AtomicBool::new(false),
            config,
        });
        let mut threads = Vec::new();
        for i in 0..inner.config.threads {
            let (inner, queries) = (inner.clone(), queryable.handler().clone());
            threads.push(spawn(format!("flatcrypt-cloud-{i}"), move || {
                inner.serve(&queries)
            })?);
        }
        let reaper = inner.clone();
        threads.push(spawn("flatcrypt-cloud-reaper".into(), move || {
            reaper.reap()
        })?);
        Ok(Server {
            inner,
            threads,
            queryable: Some(queryable),
            zenoh,
        })
    }

    /// The counters now.
    pub fn stats(&self) -> ServerStats {
        let c = &self.inner.counters;
        let r = |code| c.rejected[slot(code)].load(Ordering::Relaxed);
        ServerStats {
            open_sessions: self.inner.table.len(),
            opened: c.opened.load(Ordering::Relaxed),
            closed: c.closed.load(Ordering::Relaxed),
            expired: c.expired.load(Ordering::Relaxed),
            steps: c.steps.load(Ordering::Relaxed),
            rejected: Rejections {
                malformed: r(ErrorCode::Malformed),
                oversized: r(ErrorCode::Oversized),
                unknown_session: r(ErrorCode::UnknownSession),
                fingerprint: r(ErrorCode::Fingerprint),
                sequence: r(ErrorCode::Sequence),
                misrouted: r(ErrorCode::Misrouted),
                busy: r(ErrorCode::Busy),
                service: r(ErrorCode::Service),
            },
        }
    }

    /// The Zenoh session (for its id and links, e.g. in a log line).
    pub fn zenoh(&self) -> &zenoh::Session {
        &self.zenoh
    }

    /// Stop serving: undeclare the queryable, join the workers (each
    /// finishes its current request), free every session, close Zenoh.
    pub fn shutdown(mut self) {
        self.stop();
    }

    fn stop(&mut self) {
        self.inner.stop.store(true, Ordering::Relaxed);
        if let Some(q) = self.queryable.take() {
            let _ = q.undeclare().wait();
        }
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        let _ = self.zenoh.close().wait();
    }
}

impl<S: CloudService> Drop for Server<S> {
    fn drop(&mut self) {
        self.stop();
    }
}

fn spawn(name: String, f: impl FnOnce() + Send + 'static) -> Result<JoinHandle<()>, NetError> {
    std::thread::Builder::new()
        .name(name)
        .spawn(f)
        .map_err(NetError::Thread)
}

/// How often idle threads look at the stop flag.
const POLL: Duration = Duration::from_millis(50);

impl<S: CloudService> Inner<S> {
    fn serve(&self, queries: &FifoChannelHandler<Query>) {
        while !self.stop.load(Ordering::Relaxed) {
            match queries.recv_timeout(POLL) {
                Ok(Some(query)) => self.answer(&query),
                Ok(None) => {}
                Err(_) => return, // queryable undeclared
            }
        }
    }

    fn reap(&self) {
        let idle = self.config.idle_timeout;
        let period = (idle / 4).clamp(Duration::from_millis(1), POLL);
        let mut next = Instant::now() + period;
        while !self.stop.load(Ordering::Relaxed) {
            std::thread::sleep(POLL.min(period));
            if Instant::now() < next {
                continue;
            }
            next = Instant::now() + period;
            for session in self.table.expire(idle) {
                self.counters.expired.fetch_add(1, Ordering::Relaxed);
                (self.on_event)(&ServerEvent::Expired { session });
            }
        }
    }

    fn answer(&self, query: &Query) {
        let key = query.key_expr().as_str();
        let frame = match self.process(key, query) {
            Ok((header, body)) => encode(&header, &body, usize::MAX),
            Err(refusal) => {
                self.counters.rejected[slot(refusal.code)].fetch_add(1, Ordering::Relaxed);
                (self.on_event)(&ServerEvent::Rejected {
                    code: refusal.code,
                    session: refusal.echo.map(|h| h.session).filter(|&s| s != 0),
                    reason: refusal.reason.clone(),
                });
                let echo = refusal.echo.unwrap_or(Header {
                    kind: Kind::Error,
                    session: 0,
                    seq: 0,
                    fingerprint: 0,
                });
                let header = Header {
                    kind: Kind::Error,
                    ..echo
                };
                encode(
                    &header,
                    &encode_error(refusal.code, &refusal.reason),
                    usize::MAX,
                )
            }
        };
        // An error only means the plant is gone: nothing to do.
        if let Ok(frame) = frame {
            let _ = query.reply(query.key_expr().clone(), frame).wait();
        }
    }

    fn process(&self, key: &str, query: &Query) -> Result<(Header, Vec<u8>), Refusal> {
        let max_body = self.config.link.max_body;
        let route = Route::parse(&self.config.link.cloud, key)
            .ok_or_else(|| refuse(ErrorCode::Misrouted, None, format!("no route {key}")))?;
        let payload = query.payload().map(|p| p.to_bytes()).unwrap_or_default();
        if payload.len() > HEADER_BYTES + max_body {
            let len = payload.len().saturating_sub(HEADER_BYTES) as u64;
            let e = DecodeError::Oversized {
                len,
                max: max_body as u64,
            };
            return Err(refuse(ErrorCode::Oversized, None, e));
        }
        let msg = decode(&payload, max_body).map_err(|e| {
            let code = match e {
                DecodeError::Oversized { .. } => ErrorCode::Oversized,
                _ => ErrorCode::Malformed,
            };
            refuse(code, None, e)
        })?;
        let h = msg.header;
        if h.kind != route.kind() {
            let why = format!("{:?} message on the {:?} key {key}", h.kind, route.kind());
            return Err(refuse(ErrorCode::Misrouted, Some(h), why));
        }
        match route {
            Route::Setup => self.setup(h, msg.body),
            Route::Step(id) | Route::Close(id) => {
                if h.session != id {
                    let why = format!("header session {:016x} on key {key}", h.session);
                    return Err(refuse(ErrorCode::Misrouted, Some(h), why));
                }
                self.request(h, msg.body)
            }
        }
    }

    fn setup(&self, h: Header, body: &[u8]) -> Result<(Header, Vec<u8>), Refusal> {
        let busy = || {
            let why = format!("{} sessions open", self.config.max_sessions);
            refuse(ErrorCode::Busy, Some(h), why)
        };
        if !self.table.has_room() {
            return Err(busy());
        }
        let (state, reply) =
            match catch_unwind(AssertUnwindSafe(|| self.service.setup(h.fingerprint, body))) {
                Ok(Ok(done)) => done,
                Ok(Err(e)) => return Err(refuse(ErrorCode::Service, Some(h), e)),
                Err(_) => return Err(refuse(ErrorCode::Service, Some(h), "setup panicked")),
            };
        let session = self
            .table
            .insert(state, h.fingerprint, h.seq)
            .map_err(|_| busy())?;
        self.counters.opened.fetch_add(1, Ordering::Relaxed);
        (self.on_event)(&ServerEvent::Opened {
            session,
            fingerprint: h.fingerprint,
        });
        let header = Header {
            kind: Kind::Ok,
            session,
            ..h
        };
        Ok((header, reply))
    }

    fn request(&self, h: Header, body: &[u8]) -> Result<(Header, Vec<u8>), Refusal> {
        let entry = self.table.get(h.session).ok_or_else(|| {
            let why = format!("session {:016x} is not open", h.session);
            refuse(ErrorCode::UnknownSession, Some(h), why)
        })?;
        let mut entry = lock(&entry);
        if h.fingerprint != entry.fingerprint {
            let why = format!(
                "fingerprint {:016x}, the session's plan is {:016x}",
                h.fingerprint, entry.fingerprint
            );
            return Err(refuse(ErrorCode::Fingerprint, Some(h), why));
        }
        if h.seq <= entry.last_seq {
            let why = format!("sequence number {} after {}", h.seq, entry.last_seq);
            return Err(refuse(ErrorCode::Sequence, Some(h), why));
        }
        entry.last_seq = h.seq;
        entry.last_seen = Instant::now();
        let ok = Header {
            kind: Kind::Ok,
            ..h
        };
        if h.kind == Kind::Close {
            drop(entry);
            if self.table.remove(h.session) {
                self.counters.closed.fetch_add(1, Ordering::Relaxed);
                (self.on_event)(&ServerEvent::Closed { session: h.session });
            }
            return Ok((ok, Vec::new()));
        }
        match catch_unwind(AssertUnwindSafe(|| {
            self.service.step(&mut entry.state, body)
        })) {
            Ok(Ok(reply)) => {
                self.counters.steps.fetch_add(1, Ordering::Relaxed);
                Ok((ok, reply))
            }
            Ok(Err(e)) => Err(refuse(ErrorCode::Service, Some(h), e)),
            Err(_) => {
                // The state may be half-updated: the session cannot go on.
                drop(entry);
                self.table.remove(h.session);
                Err(refuse(
                    ErrorCode::Service,
                    Some(h),
                    "step panicked; session freed",
                ))
            }
        }
    }
}
