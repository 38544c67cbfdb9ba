//! The plant side: open a session on a cloud, send samples, count traffic.
//!
//! Every wait is bounded: opening the link by the connect timeout, a setup
//! by the setup timeout, a step by the request timeout. A lost session (the
//! cloud restarted or freed it) is reported as
//! [`NetError::is_session_lost`]; the plant then keeps its physical loop on
//! its fallback input and opens a new session with a fresh setup
//! ([`Client::setup`]; `session::Remote` paces those attempts). The Zenoh
//! link itself re-opens by itself.

use std::time::{Duration, Instant};

use zenoh::Wait;
use zenoh::query::{ConsolidationMode, QueryTarget};

use super::NetError;
use super::config::{ClientConfig, Role};
use super::keys::Route;
use super::message::{ErrorCode, Header, Kind, decode, decode_error, encode};

/// Traffic and fault counts of one client, for `report.json` → `network`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ClientCounters {
    /// Bytes of request messages sent (headers included).
    pub bytes_up: u64,
    /// Bytes of reply messages received (headers included).
    pub bytes_down: u64,
    /// Requests answered (setups, steps, closes).
    pub replies: u64,
    /// Requests that got no reply in time (or found no cloud).
    pub timeouts: u64,
    /// Requests the cloud refused.
    pub rejected: u64,
    /// Sessions lost (the cloud no longer knew them).
    pub sessions_lost: u64,
    /// Sessions re-opened after one was lost.
    pub reconnects: u64,
    /// Bytes of the last successful setup request.
    pub setup_bytes: u64,
    /// Round trip of the last successful setup.
    pub setup_time: Duration,
    /// Steps answered, whose round trips the next three fields sum up.
    pub rtt_count: u64,
    /// Sum of the steps' round trips.
    pub rtt_total: Duration,
    /// Longest step round trip.
    pub rtt_max: Duration,
}

/// A reply body and how long its round trip took.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reply {
    /// The cloud's reply body.
    pub body: Vec<u8>,
    /// From sending the request to decoding the reply.
    pub rtt: Duration,
}

#[derive(Debug, Clone, Copy)]
struct Open {
    id: u64,
    fingerprint: u64,
    seq: u64,
}

/// A plant's link to one cloud.
#[derive(Debug)]
pub struct Client {
    config: ClientConfig,
    zenoh: zenoh::Session,
    open: Option<Open>,
    lost: bool,
    counters: ClientCounters,
}

impl Client {
    /// Open the Zenoh link to the configured endpoints; fails after the
    /// connect timeout if none answers.
    pub fn connect(config: ClientConfig) -> Result<Client, NetError> {
        config.check()?;
        let zconfig = config
            .link
            .zenoh(Role::Peer { max_transports: 4 }, config.request_timeout)?;
        let zenoh = zenoh::open(zconfig)
            .wait()
            .map_err(NetError::zenoh("open"))?;
        Ok(Client {
            config,
            zenoh,
            open: None,
            lost: false,
            counters: ClientCounters::default(),
        })
    }

    /// Open a session: `body` is the plan's public part and the evaluation
    /// keys, `fingerprint` the plan's. Any previous session is forgotten
    /// (the cloud frees it after its idle timeout).
    pub fn setup(&mut self, fingerprint: u64, body: &[u8]) -> Result<Reply, NetError> {
        self.open = None;
        let header = Header {
            kind: Kind::Setup,
            session: 0,
            seq: 0,
            fingerprint,
        };
        let timeout = self.config.setup_timeout;
        let (reply, sent) = self.request(Route::Setup, header, body, timeout)?;
        self.counters.setup_bytes = sent;
        self.counters.setup_time = reply.1.rtt;
        if self.lost {
            self.lost = false;
            self.counters.reconnects += 1;
        }
        self.open = Some(Open {
            id: reply.0,
            fingerprint,
            seq: 0,
        });
        Ok(reply.1)
    }

    /// One sample of the open session, waiting at most the request timeout.
    pub fn step(&mut self, body: &[u8]) -> Result<Reply, NetError> {
        self.step_within(body, self.config.request_timeout)
    }

    /// One sample, waiting at most `timeout` (a real-time plant passes what
    /// is left of its period). A reply later than that is dropped by Zenoh;
    /// the session goes on with the next sequence number.
    pub fn step_within(&mut self, body: &[u8], timeout: Duration) -> Result<Reply, NetError> {
        self.send(Kind::Step, body, timeout).map(|(_, reply)| reply)
    }

    /// Close the open session (the cloud frees it now rather than after
    /// its idle timeout).
    pub fn close(&mut self) -> Result<(), NetError> {
        let done = self.send(Kind::Close, &[], self.config.request_timeout);
        self.open = None;
        done.map(|_| ())
    }

    /// The open session's id, if any.
    pub fn session(&self) -> Option<u64> {
        self.open.map(|o| o.id)
    }

    /// The counters now.
    pub fn counters(&self) -> ClientCounters {
        self.counters
    }

    /// The Zenoh session (for its id and links, e.g. in a log line).
    pub fn zenoh(&self) -> &zenoh::Session {
        &self.zenoh
    }

    fn send(
        &mut self,
        kind: Kind,
        body: &[u8],
        timeout: Duration,
    ) -> Result<(u64, Reply), NetError> {
        let mut open = self.open.ok_or(NetError::NoSession)?;
        open.seq += 1;
        self.open = Some(open);
        let route = match kind {
            Kind::Close => Route::Close(open.id),
            _ => Route::Step(open.id),
        };
        let header = Header {
            kind,
            session: open.id,
            seq: open.seq,
            fingerprint: open.fingerprint,
        };
        let result = self.request(route, header, body, timeout);
        match &result {
            Ok(((_, reply), _)) if kind == Kind::Step => {
                let c = &mut self.counters;
                c.rtt_count += 1;
                c.rtt_total += reply.rtt;
                c.rtt_max = c.rtt_max.max(reply.rtt);
            }
            Err(e) if e.is_session_lost() => {
                self.open = None;
                self.lost = true;
                self.counters.sessions_lost += 1;
            }
            _ => {}
        }
        result.map(|(reply, _)| reply)
    }

    /// One query; returns (session id of the reply, reply) and the bytes sent.
    fn request(
        &mut self,
        route: Route,
        header: Header,
        body: &[u8],
        timeout: Duration,
    ) -> Result<((u64, Reply), u64), NetError> {
        let max_body = self.config.link.max_body;
        let frame = encode(&header, body, max_body).map_err(NetError::Encode)?;
        let sent = frame.len() as u64;
        let key = route.key(&self.config.link.cloud);
        let start = Instant::now();
        let replies = self
            .zenoh
            .get(&key)
            .payload(frame)
            .target(QueryTarget::BestMatching)
            .consolidation(ConsolidationMode::None)
            .timeout(timeout)
            .wait()
            .map_err(NetError::zenoh("query"))?;
        self.counters.bytes_up += sent;
        // Zenoh ends the query at `timeout`; the grace covers its bookkeeping.
        let deadline = start + timeout + Duration::from_millis(100);
        let reply = match replies.recv_deadline(deadline) {
            Ok(Some(reply)) => reply,
            Ok(None) => return Err(self.timed_out(&key, timeout)),
            Err(_) if start.elapsed() >= timeout => return Err(self.timed_out(&key, timeout)),
            Err(_) => {
                self.counters.timeouts += 1;
                return Err(NetError::NoCloud { key });
            }
        };
        let bytes = match reply.result() {
            Ok(sample) => sample.payload().to_bytes(),
            // Zenoh's own answer when the query times out.
            Err(_) if start.elapsed() >= timeout => return Err(self.timed_out(&key, timeout)),
            Err(e) => {
                self.counters.rejected += 1;
                let reason = String::from_utf8_lossy(&e.payload().to_bytes()).into_owned();
                return Err(NetError::Rejected {
                    code: ErrorCode::Unknown,
                    reason,
                });
            }
        };
        self.counters.bytes_down += bytes.len() as u64;
        let msg = decode(&bytes, max_body).map_err(NetError::BadReply)?;
        let h = msg.header;
        if h.kind == Kind::Error {
            self.counters.rejected += 1;
            let (code, reason) = decode_error(msg.body);
            return Err(NetError::Rejected { code, reason });
        }
        let matches = h.kind == Kind::Ok
            && h.seq == header.seq
            && h.fingerprint == header.fingerprint
            && (h.session == header.session || (route == Route::Setup && h.session != 0));
        if !matches {
            return Err(NetError::ReplyMismatch {
                sent: header,
                got: h,
            });
        }
        self.counters.replies += 1;
        let reply = Reply {
            body: msg.body.to_vec(),
            rtt: start.elapsed(),
        };
        Ok(((h.session, reply), sent))
    }

    fn timed_out(&mut self, key: &str, after: Duration) -> NetError {
        self.counters.timeouts += 1;
        NetError::Timeout {
            key: key.to_string(),
            after,
        }
    }
}
