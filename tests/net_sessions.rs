//! The cloud's session table over many plants: 20 plant sessions of the
//! real service that come and go (half closing, half vanishing) leave no
//! session state behind, and every one of them tracks its samples.
#![cfg(feature = "net")]

mod net_support;

use flatcrypt::closed_loop::net::{Client, CloudService, Server};
use flatcrypt::closed_loop::output::progress::Progress;
use flatcrypt::closed_loop::output::record::Recording;
use flatcrypt::closed_loop::run::run_over;
use flatcrypt::closed_loop::session::{BuiltinCloud, Remote, SessionError};
use flatcrypt::closed_loop::{Plan, PlanOptions};
use flatcrypt::flat::systems::DoubleIntegrator;
use net_support::{Live, client_config, eventually, server_config, tcp_endpoint};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

/// The cloud program's service, counting the sessions it holds alive.
struct Counted {
    live: Arc<AtomicUsize>,
}

impl CloudService for Counted {
    type Session = (<BuiltinCloud as CloudService>::Session, Live);
    type Error = SessionError;

    fn setup(
        &self,
        fingerprint: u64,
        body: &[u8],
    ) -> Result<(Self::Session, Vec<u8>), Self::Error> {
        let (session, ready) = BuiltinCloud.setup(fingerprint, body)?;
        self.live.fetch_add(1, Ordering::SeqCst);
        Ok(((session, Live(self.live.clone())), ready))
    }

    fn step(&self, session: &mut Self::Session, body: &[u8]) -> Result<Vec<u8>, Self::Error> {
        BuiltinCloud.step(&mut session.0, body)
    }
}

#[test]
fn twenty_sessions_that_come_and_go_leave_nothing_behind() {
    let endpoint = tcp_endpoint();
    let mut config = server_config(&endpoint);
    config.idle_timeout = Duration::from_secs(1);
    let live = Arc::new(AtomicUsize::new(0));
    let server = Server::start(config, Counted { live: live.clone() }, |_| {}).unwrap();

    let system = DoubleIntegrator::default();
    let mut opts = PlanOptions::default();
    opts.config.horizon = 5.0 * opts.config.period;
    let plan = Plan::new(&system, &opts).unwrap();
    let quiet = Progress::new(0, "", true);
    for i in 0..20 {
        let mut plant = plan.plant(None).unwrap();
        let client = Client::connect(client_config(&endpoint)).unwrap();
        let mut remote = Remote::open(&system, &plan, &mut plant, client, |_| {}).unwrap();
        let mut rec =
            Recording::new(["x", "y", "vx", "vy"], ["a", "b", "c", "d"], ["u", "w"]).unwrap();
        let stats = run_over(&system, &plan, &mut remote, "encrypted", &mut rec, &quiet).unwrap();
        assert_eq!(stats.steps, 5, "session {i}");
        assert_eq!(stats.fallback_samples, 0, "session {i}");
        if i % 2 == 0 {
            remote.close().unwrap();
        } // else the plant vanishes: the idle timeout frees its session.
    }
    assert!(
        eventually(Duration::from_secs(10), || server.stats().open_sessions
            == 0
            && live.load(Ordering::SeqCst) == 0),
        "{:?}, {} alive",
        server.stats(),
        live.load(Ordering::SeqCst)
    );
    let s = server.stats();
    assert_eq!((s.opened, s.closed, s.expired), (20, 10, 10), "{s:?}");
    assert_eq!(s.steps, 100);
    assert_eq!(s.rejected.total(), 0, "{s:?}");
}
