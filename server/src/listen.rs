//! The accept loop (issue #17 items 3–4): `axum::serve` has no first-byte or
//! idle timeout, no connection bound and a graceful shutdown that waits
//! forever for a half-sent request (hyper issues #3756, #3188; ECOSYSTEM.md
//! "Server timeouts and shutdown"). So each accepted socket is served here
//! by hyper's HTTP/1 connection builder (the server speaks HTTP/1.1 only,
//! as before; hyper-util's `auto` builder would add the h2 crate for no
//! client we have, and its version sniffing read is not covered by the
//! header timeout):
//!
//! - at most `max_connections` open at once; further ones are closed at once;
//! - a connection that sends no byte within `idle_timeout` is closed;
//! - a request head (the first one, and every one after a kept-alive
//!   response) must arrive within `header_read_timeout`;
//! - a request body may pause at most `body_read_timeout` between chunks
//!   (tower-http `RequestBodyTimeout`, the handler's extractor then fails);
//! - on shutdown every connection is asked to finish its request and close,
//!   and whatever is still open `shutdown_timeout` later is dropped.

use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Semaphore, watch};
use tokio::task::JoinSet;
use tower_http::timeout::RequestBodyTimeout;

/// Connection-level limits (from `Limits`).
#[derive(Debug, Clone, Copy)]
pub struct ConnLimits {
    pub max_connections: usize,
    pub idle_timeout: Duration,
    pub header_read_timeout: Duration,
    pub body_read_timeout: Duration,
    pub shutdown_timeout: Duration,
}

impl ConnLimits {
    pub fn from_limits(l: &crate::config::Limits) -> Self {
        Self {
            max_connections: l.max_connections,
            idle_timeout: Duration::from_secs_f64(l.idle_connection_timeout_s),
            header_read_timeout: Duration::from_secs_f64(l.header_read_timeout_s),
            body_read_timeout: Duration::from_secs_f64(l.body_read_timeout_s),
            shutdown_timeout: Duration::from_secs_f64(l.shutdown_timeout_s),
        }
    }
}

/// Serve `router` on `listener` until `stop` turns `true`, then drain the
/// open connections for at most `shutdown_timeout` and drop the rest.
pub async fn serve(
    listener: TcpListener,
    router: Router,
    limits: ConnLimits,
    mut stop: watch::Receiver<bool>,
) {
    let permits = Arc::new(Semaphore::new(limits.max_connections.max(1)));
    let for_conns = stop.clone();
    let mut conns = JoinSet::new();
    loop {
        tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((socket, _)) => {
                    let Ok(permit) = permits.clone().try_acquire_owned() else {
                        tracing::debug!("--max-connections reached: closing a new connection");
                        continue;
                    };
                    let (router, stop) = (router.clone(), for_conns.clone());
                    conns.spawn(async move {
                        serve_connection(socket, router, limits, stop).await;
                        drop(permit);
                    });
                }
                // EMFILE and friends: back off instead of spinning.
                Err(e) => {
                    tracing::warn!("accept failed: {e}");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
            },
            Some(_) = conns.join_next(), if !conns.is_empty() => {}
            _ = stop.wait_for(|s| *s) => break,
        }
    }
    drop(listener);
    drain(conns, limits.shutdown_timeout).await;
}

/// Wait for the connections to finish, up to `deadline`; abort the rest.
async fn drain(mut conns: JoinSet<()>, deadline: Duration) {
    let all_done = async { while conns.join_next().await.is_some() {} };
    if tokio::time::timeout(deadline, all_done).await.is_err() {
        tracing::warn!(
            "shutdown deadline ({deadline:?}) passed: dropping {} open connection(s)",
            conns.len()
        );
        conns.shutdown().await;
    }
}

async fn serve_connection(
    socket: TcpStream,
    router: Router,
    limits: ConnLimits,
    mut stop: watch::Receiver<bool>,
) {
    let _ = socket.set_nodelay(true);
    if !sends_within(&socket, limits.idle_timeout, &mut stop).await {
        return;
    }
    let mut builder = hyper::server::conn::http1::Builder::new();
    builder
        .timer(TokioTimer::new())
        .header_read_timeout(limits.header_read_timeout)
        .keep_alive(true);
    let service =
        TowerToHyperService::new(RequestBodyTimeout::new(router, limits.body_read_timeout));
    let conn = builder
        .serve_connection(TokioIo::new(socket), service)
        .with_upgrades();
    tokio::pin!(conn);
    tokio::select! {
        _ = conn.as_mut() => return,
        _ = stop.wait_for(|s| *s) => {}
    }
    // Finish the request in flight (if any), then close; `drain` enforces
    // the deadline.
    conn.as_mut().graceful_shutdown();
    let _ = conn.await;
}

/// Did the peer send a first byte within `timeout` (and before shutdown)?
async fn sends_within(
    socket: &TcpStream,
    timeout: Duration,
    stop: &mut watch::Receiver<bool>,
) -> bool {
    let mut byte = [0u8; 1];
    tokio::select! {
        r = tokio::time::timeout(timeout, socket.peek(&mut byte)) => matches!(r, Ok(Ok(n)) if n > 0),
        _ = stop.wait_for(|s| *s) => false,
    }
}
