//! The accept loop: hyper's connection builder driven by hand in place of
//! `axum::serve`, for the three limits that keep slow and idle clients from
//! holding the server's sockets (docs/model.md §11.6):
//!
//! - **Header timeout** — hyper's own `header_read_timeout` (with tokio's
//!   timer, which `axum::serve` does not set, so there it never fires): a
//!   connection that has not sent a whole request head in time is closed.
//!   hyper starts that clock whenever it starts reading a head, so it also
//!   bounds the wait for the next request on a keep-alive HTTP/1 connection.
//! - **Idle timeout** — a connection with no request in flight and no bytes
//!   either way for that long is shut down gracefully (HTTP/2 included).
//! - **Connection cap** — at most `max_connections` are served at once
//!   (one permit of a [`Semaphore`] each); a connection beyond it gets a
//!   short 503 problem and is closed, instead of waiting unanswered in the
//!   kernel's backlog. The process's open-file limit is raised to fit.
//!
//! Shutdown: stop accepting, ask every connection to finish its request in
//! flight and close ([`hyper_util::server::conn::auto::Connection::graceful_shutdown`]),
//! and wait until all have closed.

use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::task::{Context, Poll};
use std::time::{Duration, Instant};

use axum::Router;
use axum::body::Body;
use hyper::body::Incoming;
use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
use hyper_util::server::conn::auto;
use tokio::io::{AsyncRead, AsyncWrite, AsyncWriteExt, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{OwnedSemaphorePermit, Semaphore, watch};

/// The connection limits (from `ServeArgs`).
#[derive(Debug, Clone, Copy)]
pub struct ConnectionLimits {
    pub header_timeout: Duration,
    pub idle_timeout: Duration,
    pub max_connections: u32,
}

/// Serves `router` on `listener` until `shutdown` resolves, then finishes
/// the requests in flight and returns once every connection is closed.
pub async fn serve(
    listener: TcpListener,
    router: Router,
    limits: ConnectionLimits,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let mut builder = auto::Builder::new(TokioExecutor::new());
    builder
        .http1()
        .timer(TokioTimer::new())
        .header_read_timeout(limits.header_timeout);
    builder.http2().timer(TokioTimer::new());
    let builder = Arc::new(builder);
    let slots = Arc::new(Semaphore::new(limits.max_connections as usize));
    let open = Arc::new(AtomicUsize::new(0));
    let (stop, stopping) = watch::channel(false);
    tokio::pin!(shutdown);
    loop {
        let (tcp, _peer) = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok(conn) => conn,
                Err(e) => {
                    // Per-connection errors (the client reset before the
                    // accept) are nothing; out of file descriptors and the
                    // like pass with time, so wait a little instead of spinning.
                    if !is_connection_error(&e) {
                        tracing::warn!("accept failed: {e}");
                        tokio::time::sleep(Duration::from_millis(50)).await;
                    }
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        if let Err(e) = tcp.set_nodelay(true) {
            tracing::debug!("cannot set TCP_NODELAY: {e}");
        }
        match slots.clone().try_acquire_owned() {
            Ok(slot) => {
                let n = open.fetch_add(1, Ordering::Relaxed) + 1;
                super::metrics::set_open_connections(n);
                tokio::spawn(serve_connection(
                    tcp,
                    router.clone(),
                    builder.clone(),
                    limits.idle_timeout,
                    stopping.clone(),
                    Slot {
                        _slot: slot,
                        open: open.clone(),
                    },
                ));
            }
            Err(_) => {
                tokio::spawn(refuse_connection(tcp, limits.max_connections));
            }
        }
    }
    drop(listener);
    let _ = stop.send(true);
    // Every connection holds a slot until it is closed.
    let _ = slots.acquire_many(limits.max_connections).await;
    Ok(())
}

/// A connection's place among `max_connections`; counts the open ones.
struct Slot {
    _slot: OwnedSemaphorePermit,
    open: Arc<AtomicUsize>,
}

impl Drop for Slot {
    fn drop(&mut self) {
        let n = self.open.fetch_sub(1, Ordering::Relaxed) - 1;
        super::metrics::set_open_connections(n);
    }
}

fn is_connection_error(e: &std::io::Error) -> bool {
    use std::io::ErrorKind::*;
    matches!(
        e.kind(),
        ConnectionRefused | ConnectionAborted | ConnectionReset
    )
}

/// What the idle check reads: when bytes last moved, and how many requests
/// are being answered.
#[derive(Debug)]
struct Activity {
    since: Instant,
    last_ms: AtomicU64,
    in_flight: AtomicUsize,
}

impl Activity {
    fn new() -> Self {
        Activity {
            since: Instant::now(),
            last_ms: AtomicU64::new(0),
            in_flight: AtomicUsize::new(0),
        }
    }

    fn touch(&self) {
        self.last_ms
            .store(self.since.elapsed().as_millis() as u64, Ordering::Relaxed);
    }

    fn idle_for(&self) -> Duration {
        let now = self.since.elapsed().as_millis() as u64;
        Duration::from_millis(now.saturating_sub(self.last_ms.load(Ordering::Relaxed)))
    }
}

/// Ends a request's in-flight count when its handler finishes or is dropped.
struct InFlight(Arc<Activity>);

impl Drop for InFlight {
    fn drop(&mut self) {
        self.0.in_flight.fetch_sub(1, Ordering::Relaxed);
        self.0.touch();
    }
}

async fn serve_connection(
    tcp: TcpStream,
    router: Router,
    builder: Arc<auto::Builder<TokioExecutor>>,
    idle_timeout: Duration,
    mut stopping: watch::Receiver<bool>,
    _slot: Slot,
) {
    let activity = Arc::new(Activity::new());
    let io = TokioIo::new(Watched {
        inner: tcp,
        activity: activity.clone(),
    });
    let service_activity = activity.clone();
    let service = hyper::service::service_fn(move |req: hyper::Request<Incoming>| {
        service_activity.in_flight.fetch_add(1, Ordering::Relaxed);
        let in_flight = InFlight(service_activity.clone());
        let answer = tower::ServiceExt::oneshot(router.clone(), req.map(Body::new));
        async move {
            let response = answer.await;
            drop(in_flight);
            response
        }
    });
    let conn = builder.serve_connection_with_upgrades(io, service);
    tokio::pin!(conn);
    let check_every = (idle_timeout / 4).clamp(Duration::from_millis(10), Duration::from_secs(1));
    let mut tick = tokio::time::interval(check_every);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut closing = *stopping.borrow();
    if closing {
        conn.as_mut().graceful_shutdown();
    }
    loop {
        tokio::select! {
            result = conn.as_mut() => {
                if let Err(e) = result {
                    tracing::debug!("connection closed: {e}");
                }
                break;
            }
            changed = stopping.changed(), if !closing => {
                if changed.is_err() || *stopping.borrow() {
                    closing = true;
                    conn.as_mut().graceful_shutdown();
                }
            }
            _ = tick.tick(), if !closing => {
                if activity.in_flight.load(Ordering::Relaxed) == 0
                    && activity.idle_for() >= idle_timeout
                {
                    tracing::debug!("closing a connection idle for {:?}", activity.idle_for());
                    closing = true;
                    conn.as_mut().graceful_shutdown();
                }
            }
        }
    }
}

/// Answers a connection beyond the cap with a 503 problem and closes it.
async fn refuse_connection(mut tcp: TcpStream, max_connections: u32) {
    let problem = crate::error::Problem::other(
        503,
        "/problems/overloaded",
        "The server is at capacity",
        format!(
            "the server has {max_connections} connections open, its limit (--max-connections); retry after 1 s"
        ),
    );
    let body = serde_json::to_vec(&problem).unwrap_or_default();
    let head = format!(
        "HTTP/1.1 503 Service Unavailable\r\ncontent-type: application/problem+json\r\ncontent-length: {}\r\nretry-after: 1\r\nconnection: close\r\n\r\n",
        body.len()
    );
    let write = async {
        tcp.write_all(head.as_bytes()).await?;
        tcp.write_all(&body).await?;
        tcp.shutdown().await
    };
    let _ = tokio::time::timeout(Duration::from_secs(1), write).await;
}

/// A TCP stream that notes when bytes move (for the idle check).
struct Watched {
    inner: TcpStream,
    activity: Arc<Activity>,
}

impl AsyncRead for Watched {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<std::io::Result<()>> {
        let before = buf.filled().len();
        let result = Pin::new(&mut self.inner).poll_read(cx, buf);
        if matches!(result, Poll::Ready(Ok(()))) && buf.filled().len() > before {
            self.activity.touch();
        }
        result
    }
}

impl AsyncWrite for Watched {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<std::io::Result<usize>> {
        let result = Pin::new(&mut self.inner).poll_write(cx, buf);
        if matches!(result, Poll::Ready(Ok(n)) if n > 0) {
            self.activity.touch();
        }
        result
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[std::io::IoSlice<'_>],
    ) -> Poll<std::io::Result<usize>> {
        let result = Pin::new(&mut self.inner).poll_write_vectored(cx, bufs);
        if matches!(result, Poll::Ready(Ok(n)) if n > 0) {
            self.activity.touch();
        }
        result
    }

    fn is_write_vectored(&self) -> bool {
        self.inner.is_write_vectored()
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.inner).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }
}

/// Raises the soft open-file limit to fit `connections` sockets plus the
/// process's own files (models, logs, the listener), up to the hard limit.
/// Returns the soft limit in force afterwards.
// `rlim_t` is u64 on 64-bit Linux, narrower elsewhere: the casts are not
// the same type everywhere.
#[allow(clippy::unnecessary_cast)]
pub fn raise_open_file_limit(connections: u32) -> Option<u64> {
    #[cfg(unix)]
    {
        let want = connections as u64 + 256;
        let mut limit = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: getrlimit/setrlimit write and read the struct given.
        unsafe {
            if libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit) != 0 {
                return None;
            }
            if (limit.rlim_cur as u64) < want {
                let raised = libc::rlimit {
                    rlim_cur: (want as libc::rlim_t).min(limit.rlim_max),
                    rlim_max: limit.rlim_max,
                };
                if libc::setrlimit(libc::RLIMIT_NOFILE, &raised) == 0 {
                    limit = raised;
                }
            }
        }
        if (limit.rlim_cur as u64) < want {
            tracing::warn!(
                open_file_limit = limit.rlim_cur as u64,
                max_connections = connections,
                "the open-file limit is below --max-connections plus 256; raise the hard limit (ulimit -Hn) or lower --max-connections"
            );
        }
        Some(limit.rlim_cur as u64)
    }
    #[cfg(not(unix))]
    {
        let _ = connections;
        None
    }
}
