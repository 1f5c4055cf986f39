//! A pool of ONNX Runtime sessions of one model, so that inferences of one
//! model run in parallel.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use ort::session::Session;

/// A few sessions of one model.
///
/// Why a pool: in `ort` 2.0.0-rc.15 `Session::run` takes `&mut self`
/// (some ONNX Runtime internals are not thread-safe), so one session
/// serves one inference at a time. Each session gets one intra-op thread
/// (the model is small: threads would cost more than they save, and the
/// server already runs requests in parallel), and the pool holds
/// `sessions` of them behind mutexes: a caller takes the next free one
/// (round-robin `try_lock`), and only when all are busy waits for its
/// round-robin pick. Outputs are copied out before the lock is released.
pub(super) struct SessionPool {
    sessions: Vec<Mutex<Session>>,
    next: AtomicUsize,
}

impl SessionPool {
    /// A pool of these sessions; there must be at least one.
    pub(super) fn new(sessions: Vec<Mutex<Session>>) -> Self {
        Self {
            sessions,
            next: AtomicUsize::new(0),
        }
    }

    /// Runs `f` on a free session, or waits for this call's round-robin pick.
    pub(super) fn run<T>(&self, f: impl FnOnce(&mut Session) -> T) -> T {
        let n = self.sessions.len();
        let start = self.next.fetch_add(1, Ordering::Relaxed) % n;
        for k in 0..n {
            if let Ok(mut s) = self.sessions[(start + k) % n].try_lock() {
                return f(&mut s);
            }
        }
        let mut s = self.sessions[start]
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        f(&mut s)
    }
}
