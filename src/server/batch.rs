//! The answer to a batch (`POST /v1/plan/batch`): planned and serialised chunk
//! by chunk on the blocking pool, sent whole when it is small and streamed
//! when it is large, so that no answer is ever held whole in memory.
//!
//! The worker plans `CHUNK_QUERIES` (256) queries at a time, writes their
//! JSON and hands it over a short channel. The handler gathers the chunks:
//! an answer that ends within `STREAM_AFTER_BYTES` (8 MiB) is sent whole (and
//! a timeout before its end is still a 503); a larger one is streamed from
//! there on. Either way a client that stops reading stops the work: the
//! worker gives up when a chunk waits longer than the stall limit, and the
//! cancel guard travels with the streamed body.

use std::ops::Range;
use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::body::{Body, Bytes};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;

use super::admission::Admitted;
use super::metrics;
use super::problem::ApiError;
use crate::api::json::{PLAN_JSON_BYTES, write_plan_response};
use crate::api::{PlanQuery, PlanResponse};
use crate::plan::{Cancel, CancelOnDrop, PolicyPlanner, Prepared, prepare};

/// Queries answered (and serialised) per chunk of a batch answer: with the
/// SFM's trajectories a chunk is about 7 MB of JSON.
const CHUNK_QUERIES: usize = 256;

/// A batch answer larger than this is streamed rather than sent whole.
const STREAM_AFTER_BYTES: usize = 8 << 20;

/// Fewest results per rayon task when serialising.
const RESULTS_PER_TASK: usize = 32;

/// A batch answer being made: the chunks ready so far and the worker that
/// makes them (its error, if any, once the chunks end).
pub struct BatchAnswer {
    ready: mpsc::Receiver<Bytes>,
    worker: JoinHandle<Result<(), ApiError>>,
}

impl BatchAnswer {
    /// Starts answering `queries` on the blocking pool: every query checked
    /// and the policy run ([`prepare`]), then the answers chunk by chunk,
    /// until `cancel` is set or a chunk waits longer than `stall_limit` for
    /// the client to read on. The admission permits `admitted` are held
    /// until the work has ended.
    pub fn start(
        queries: Vec<PlanQuery>,
        admitted: Admitted,
        planner: Option<Arc<dyn PolicyPlanner>>,
        cancel: Cancel,
        stall_limit: Duration,
    ) -> Self {
        let (chunks, ready) = mpsc::channel::<Bytes>(2);
        let runtime = tokio::runtime::Handle::current();
        let worker = tokio::task::spawn_blocking(move || -> Result<(), ApiError> {
            let _admitted = admitted;
            let started = Instant::now();
            let prepared = prepare(&queries, planner.as_deref(), true)?;
            let n = prepared.len();
            let mut start = 0;
            while start < n {
                let end = (start + CHUNK_QUERIES).min(n);
                let chunk = answer_chunk(&prepared, start..end, &cancel)?;
                // Nobody reads the answer any more, or the client stopped
                // reading it: either way the work ends and its capacity is freed.
                if let Err(e) = runtime.block_on(chunks.send_timeout(chunk, stall_limit)) {
                    return Err(ApiError::Internal(format!(
                        "the client did not read the answer on: {e}"
                    )));
                }
                start = end;
            }
            metrics::record_planner("batch", "batch", started.elapsed());
            Ok(())
        });
        BatchAnswer { ready, worker }
    }

    /// The response: the whole answer if it ends within
    /// `STREAM_AFTER_BYTES` (or the error that stopped it), else the chunks
    /// so far followed by the rest as it is made. `cancel_on_drop` is the
    /// request's guard: it goes with a streamed body, so a client that stops
    /// reading stops the planning too.
    pub async fn respond(self, cancel_on_drop: CancelOnDrop) -> Result<Response, ApiError> {
        let BatchAnswer { mut ready, worker } = self;
        let mut head: Vec<Bytes> = Vec::new();
        let mut buffered = 0;
        while buffered <= STREAM_AFTER_BYTES {
            match ready.recv().await {
                Some(chunk) => {
                    buffered += chunk.len();
                    head.push(chunk);
                }
                None => {
                    // The whole answer is here, or planning failed before it.
                    worker
                        .await
                        .map_err(|e| ApiError::Internal(format!("planning task failed: {e}")))??;
                    let mut body = Vec::with_capacity(buffered);
                    for chunk in head {
                        body.extend_from_slice(&chunk);
                    }
                    return Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response());
                }
            }
        }
        let body = streamed(head, ready, worker, cancel_on_drop);
        Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response())
    }
}

/// The JSON of the answers to the queries `range`, as the batch answer's
/// next chunk: the opening `{"results":[` before the first, a comma before
/// every later one, the closing `]}` after the last. Each query is counted
/// in `pedplan_planned_queries_total` as its answer is made.
fn answer_chunk(
    prepared: &Prepared<'_>,
    range: Range<usize>,
    cancel: &Cancel,
) -> Result<Bytes, ApiError> {
    let (first, last) = (range.start == 0, range.end == prepared.len());
    let results = prepared.answer_with(range, cancel, &metrics::record_planned)?;
    let mut out = Vec::with_capacity(results.len() * PLAN_JSON_BYTES + 16);
    out.extend_from_slice(if first { br#"{"results":["# } else { b"," });
    write_results(&mut out, &results);
    drop(results);
    if last {
        out.extend_from_slice(b"]}");
    }
    Ok(Bytes::from(out))
}

/// A body of the chunks in `head`, then the rest as the worker makes them.
/// Should planning fail after the head was sent, the body ends in an error
/// (hyper then cuts the connection) rather than in a silently truncated
/// document.
fn streamed(
    head: Vec<Bytes>,
    ready: mpsc::Receiver<Bytes>,
    worker: JoinHandle<Result<(), ApiError>>,
    cancel_on_drop: CancelOnDrop,
) -> Body {
    let rest =
        futures_util::stream::unfold(Some((ready, worker, cancel_on_drop)), |state| async move {
            let (mut ready, worker, guard) = state?;
            match ready.recv().await {
                Some(chunk) => Some((Ok(chunk), Some((ready, worker, guard)))),
                None => match worker.await {
                    Ok(Ok(())) => None,
                    Ok(Err(e)) => Some((Err(std::io::Error::other(format!("{e:?}"))), None)),
                    Err(e) => Some((Err(std::io::Error::other(e.to_string())), None)),
                },
            }
        });
    let head = futures_util::stream::iter(head.into_iter().map(Ok::<_, std::io::Error>));
    Body::from_stream(futures_util::StreamExt::chain(head, rest))
}

/// `results` as JSON array items (comma-separated, no brackets), written
/// by [`write_plan_response`] on rayon's pool: a thousand plans are about a
/// megabyte of numbers, which one core takes a millisecond to format.
fn write_results(out: &mut Vec<u8>, results: &[PlanResponse]) {
    use rayon::prelude::*;
    let write = |out: &mut Vec<u8>, results: &[PlanResponse]| {
        for (i, r) in results.iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            write_plan_response(out, r);
        }
    };
    if results.len() < 2 * RESULTS_PER_TASK {
        return write(out, results);
    }
    let parts: Vec<Vec<u8>> = results
        .par_chunks(RESULTS_PER_TASK)
        .map(|chunk| {
            let mut part = Vec::with_capacity(chunk.len() * PLAN_JSON_BYTES);
            write(&mut part, chunk);
            part
        })
        .collect();
    for (i, part) in parts.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        out.extend_from_slice(part);
    }
}

/// The JSON of `BatchResponse { results }`, byte for byte what serde_json
/// writes (the batch route writes the same bytes chunk by chunk).
pub fn batch_json(results: &[PlanResponse]) -> Vec<u8> {
    let mut out = Vec::with_capacity(results.len() * PLAN_JSON_BYTES + 16);
    out.extend_from_slice(br#"{"results":["#);
    write_results(&mut out, results);
    out.extend_from_slice(b"]}");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::api::BatchResponse;
    use crate::plan::respond;
    use crate::scene::Scene;

    #[test]
    fn a_batch_serialised_in_parallel_is_byte_for_byte_what_serde_writes() {
        let results: Vec<PlanResponse> = (0..700)
            .map(|i| {
                let x = -4.0 + 8.0 * i as f64 / 699.0;
                let query = PlanQuery::policy(Scene::new(x, -x, &[]).unwrap(), Default::default());
                respond(&query, &[x * 0.5; 10], None)
            })
            .collect();
        for n in [0, 1, 255, 256, 513, 700] {
            let want = serde_json::to_vec(&BatchResponse {
                results: results[..n].to_vec(),
            })
            .unwrap();
            assert_eq!(batch_json(&results[..n]), want, "{n} results");
        }
    }
}
