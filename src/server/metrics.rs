//! Prometheus metrics: what `GET /metrics` shows and where the numbers come from.
//!
//! - `http_requests_total{method,route,status}` and
//!   `http_request_duration_seconds{method,route,status}` (histogram), from the
//!   [`track`] middleware around every request. `route` is the matched route
//!   template (`/v1/plan`), never the raw path, so unknown paths cannot blow up
//!   the label set: they all count as `unmatched`.
//! - `pedplan_planner_duration_seconds{endpoint,planner}` (histogram): time spent
//!   planning in the blocking pool, per endpoint and planner.
//! - `pedplan_batch_queries` (histogram): queries per batch.
//! - `pedplan_policy_batch_queries` (histogram): lone `/v1/plan` policy
//!   queries answered together by one ONNX Runtime call (the micro-batcher).
//! - `pedplan_models_loaded` (gauge).
//! - `pedplan_planned_queries_total{planner}` (counter): queries planned, by
//!   planner (`policy`, `optimizer`), counted by the server as the planning
//!   core makes each answer ([`record_planned`], handed to
//!   `Prepared::answer_with` by the routes, and by the micro-batcher for its
//!   answers); it stops growing when abandoned work is cancelled.
//! - `pedplan_refused_requests_total` (counter): requests refused with 503
//!   overloaded by the admission control.
//! - `pedplan_open_connections` (gauge).
//!
//! The recorder is process-global (the `metrics` facade is), installed once;
//! several servers in one process (the tests) share it. Histograms buffer raw
//! samples until they are rendered or upkept, so [`spawn_upkeep`] drains them
//! every few seconds to keep memory flat when nobody scrapes.

use std::sync::OnceLock;
use std::time::{Duration, Instant};

use axum::extract::{MatchedPath, Request};
use axum::middleware::Next;
use axum::response::Response;
use metrics::{Counter, Gauge, Histogram, Label, SharedString};
use metrics_exporter_prometheus::{Matcher, PrometheusBuilder, PrometheusHandle};

use crate::api::PlannerKind;

/// Latency buckets, seconds: 50 µs to 30 s.
const SECONDS_BUCKETS: &[f64] = &[
    0.00005, 0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0,
    2.5, 5.0, 10.0, 30.0,
];
/// Batch-size buckets, queries.
const BATCH_BUCKETS: &[f64] = &[1.0, 10.0, 100.0, 1000.0, 10000.0];
/// Micro-batch buckets, queries (at most `batcher::MAX_BATCH`).
const MICRO_BATCH_BUCKETS: &[f64] = &[1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0];

/// The route label of requests that matched no route.
const UNMATCHED: &str = "unmatched";

/// The planners of `pedplan_planned_queries_total{planner}`.
const PLANNERS: &[&str] = &["policy", "optimizer"];

/// The process's Prometheus recorder, once [`handle`] has installed it.
static HANDLE: OnceLock<PrometheusHandle> = OnceLock::new();

/// The process's Prometheus recorder, installed on first use.
pub fn handle() -> PrometheusHandle {
    HANDLE
        .get_or_init(|| {
            let recorder = PrometheusBuilder::new()
                .set_buckets_for_metric(Matcher::Suffix("_seconds".into()), SECONDS_BUCKETS)
                .and_then(|b| {
                    b.set_buckets_for_metric(
                        Matcher::Full("pedplan_batch_queries".into()),
                        BATCH_BUCKETS,
                    )
                })
                .and_then(|b| {
                    b.set_buckets_for_metric(
                        Matcher::Full("pedplan_policy_batch_queries".into()),
                        MICRO_BATCH_BUCKETS,
                    )
                })
                .expect("bucket lists are non-empty")
                .build_recorder();
            let handle = recorder.handle();
            // Another recorder may already be global (e.g. a host program's);
            // then our handle renders only what reaches ours, which is nothing,
            // rather than failing the server.
            if metrics::set_global_recorder(recorder).is_err() {
                tracing::warn!("a metrics recorder was already installed; /metrics will be empty");
            }
            describe();
            handle
        })
        .clone()
}

fn describe() {
    metrics::describe_counter!(
        "http_requests_total",
        "HTTP requests answered, by route and status"
    );
    metrics::describe_histogram!(
        "http_request_duration_seconds",
        metrics::Unit::Seconds,
        "Time to answer an HTTP request, by route and status"
    );
    metrics::describe_histogram!(
        "pedplan_planner_duration_seconds",
        metrics::Unit::Seconds,
        "Time spent planning (in the blocking pool), by endpoint and planner"
    );
    metrics::describe_histogram!(
        "pedplan_batch_queries",
        "Queries per /v1/plan/batch request"
    );
    metrics::describe_histogram!(
        "pedplan_policy_batch_queries",
        "Lone /v1/plan policy queries answered by one shared inference"
    );
    metrics::describe_gauge!("pedplan_models_loaded", "Policy models loaded at start");
    metrics::describe_counter!(
        "pedplan_planned_queries_total",
        "Queries planned, by planner"
    );
    metrics::describe_counter!(
        "pedplan_refused_requests_total",
        "Requests refused at once because the planning capacity was in use (503 overloaded)"
    );
    metrics::describe_gauge!("pedplan_open_connections", "Open client connections");
    // Shown from the start (at 0), not only after the first query.
    for &planner in PLANNERS {
        metrics::counter!("pedplan_planned_queries_total", "planner" => planner).increment(0);
    }
    metrics::counter!("pedplan_refused_requests_total").increment(0);
}

/// Records with the metric handle kept in `cell`, made by `make` on first
/// use, so that recording skips the registry's lookup by name and labels (a
/// hash of them and a lock). Without a cell (a series whose labels are not
/// listed), or while this process's recorder is not installed, the handle is
/// made afresh each time and not kept, so that a handle made before the
/// recorder (a no-op one) is never kept.
fn with_kept<T>(cell: Option<&'static OnceLock<T>>, make: impl Fn() -> T, record: impl FnOnce(&T)) {
    match (cell, HANDLE.get()) {
        (Some(cell), Some(_)) => record(cell.get_or_init(make)),
        _ => record(&make()),
    }
}

/// Counts one request refused by the admission control.
pub fn record_refusal() {
    static C: OnceLock<Counter> = OnceLock::new();
    with_kept(
        Some(&C),
        || metrics::counter!("pedplan_refused_requests_total"),
        |c| c.increment(1),
    );
}

/// Sets the number of open client connections.
pub fn set_open_connections(n: usize) {
    static G: OnceLock<Gauge> = OnceLock::new();
    with_kept(
        Some(&G),
        || metrics::gauge!("pedplan_open_connections"),
        |g| g.set(n as f64),
    );
}

/// Drains histogram buffers every 5 s while the server runs.
pub fn spawn_upkeep(handle: PrometheusHandle) -> tokio::task::JoinHandle<()> {
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(Duration::from_secs(5));
        loop {
            tick.tick().await;
            handle.run_upkeep();
        }
    })
}

/// The matched route of a request, carried on its response so that [`track`],
/// which runs outside the router, can label by route: its index in
/// [`ROUTES`] when listed there, else its template.
#[derive(Debug, Clone)]
struct RouteLabel(Result<usize, SharedString>);

/// The routes' templates, so that labelling a request by its route
/// allocates nothing and its series' handles are kept; a template not listed
/// here (a route added later) is still labelled, with an owned copy. The last
/// label, [`UNMATCHED`], is no template (they all start with `/`).
const ROUTES: &[&str] = &[
    "/",
    "/v1/plan",
    "/v1/plan/batch",
    "/v1/evaluate",
    "/v1/personalities",
    "/v1/models",
    "/healthz",
    "/readyz",
    "/metrics",
    "/openapi.json",
    UNMATCHED,
];

/// The standard methods and the status codes pedplan answers.
const METHODS: &[&str] = &[
    "GET", "POST", "PUT", "DELETE", "HEAD", "OPTIONS", "PATCH", "TRACE", "CONNECT",
];
const STATUSES: &[&str] = &[
    "200", "204", "400", "401", "404", "405", "408", "413", "415", "422", "500", "503",
];

/// The index of `value` in `known`, or `value` itself, owned.
fn known_index(known: &'static [&'static str], value: &str) -> Result<usize, SharedString> {
    known
        .iter()
        .position(|k| *k == value)
        .ok_or_else(|| SharedString::from_owned(value.to_string()))
}

/// The label of a [`known_index`] result (no allocation for a known value).
fn label(known: &'static [&'static str], index: &Result<usize, SharedString>) -> SharedString {
    match index {
        Ok(i) => SharedString::const_str(known[*i]),
        Err(owned) => owned.clone(),
    }
}

/// Route-level middleware: copies the matched route onto the response.
pub async fn tag_route(req: Request, next: Next) -> Response {
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map(|m| known_index(ROUTES, m.as_str()));
    let mut response = next.run(req).await;
    if let Some(route) = route {
        response.extensions_mut().insert(RouteLabel(route));
    }
    response
}

/// Series of `http_requests_total` and `http_request_duration_seconds` whose
/// method, route and status are all known: one per combination, their
/// handles kept.
const HTTP_SERIES: usize = METHODS.len() * ROUTES.len() * STATUSES.len();
static HTTP: [OnceLock<(Counter, Histogram)>; HTTP_SERIES] =
    [const { OnceLock::new() }; HTTP_SERIES];

/// Outer middleware: counts and times every request by method, route and status.
pub async fn track(req: Request, next: Next) -> Response {
    let started = Instant::now();
    let method = known_index(METHODS, req.method().as_str());
    let response = next.run(req).await;
    let elapsed = started.elapsed().as_secs_f64();
    let route = response
        .extensions()
        .get::<RouteLabel>()
        .map_or_else(|| known_index(ROUTES, UNMATCHED), |r| r.0.clone());
    let status = known_index(STATUSES, response.status().as_str());
    let labels = || {
        vec![
            Label::new("method", label(METHODS, &method)),
            Label::new("route", label(ROUTES, &route)),
            Label::new("status", label(STATUSES, &status)),
        ]
    };
    let make = || {
        (
            metrics::counter!("http_requests_total", labels()),
            metrics::histogram!("http_request_duration_seconds", labels()),
        )
    };
    let record = |(count, time): &(Counter, Histogram)| {
        count.increment(1);
        time.record(elapsed);
    };
    let series = match (&method, &route, &status) {
        (Ok(m), Ok(r), Ok(s)) => Some(&HTTP[(m * ROUTES.len() + r) * STATUSES.len() + s]),
        _ => None,
    };
    with_kept(series, make, record);
    response
}

/// The endpoints and planners that `pedplan_planner_duration_seconds` is
/// recorded for, so that their series' handles are kept.
const PLANNER_SERIES: &[(&str, &str)] = &[
    ("plan", "policy"),
    ("plan", "policy+sfm"),
    ("plan", "optimizer"),
    ("plan", "optimizer+sfm"),
    ("batch", "batch"),
];

/// Records the time one planning call took.
pub fn record_planner(endpoint: &'static str, planner: &'static str, elapsed: Duration) {
    static H: [OnceLock<Histogram>; PLANNER_SERIES.len()] =
        [const { OnceLock::new() }; PLANNER_SERIES.len()];
    let make = || {
        metrics::histogram!(
            "pedplan_planner_duration_seconds",
            "endpoint" => endpoint,
            "planner" => planner
        )
    };
    let series = PLANNER_SERIES
        .iter()
        .position(|s| *s == (endpoint, planner))
        .map(|i| &H[i]);
    with_kept(series, make, |h| h.record(elapsed.as_secs_f64()));
}

/// Counts one query planned by `planner` in
/// `pedplan_planned_queries_total{planner}` (`policy` or `optimizer`).
pub fn record_planned(planner: PlannerKind) {
    let planner = match planner {
        PlannerKind::Policy => "policy",
        PlannerKind::Optimizer => "optimizer",
    };
    static C: [OnceLock<Counter>; PLANNERS.len()] = [const { OnceLock::new() }; PLANNERS.len()];
    let series = PLANNERS.iter().position(|p| *p == planner).map(|i| &C[i]);
    with_kept(
        series,
        || metrics::counter!("pedplan_planned_queries_total", "planner" => planner),
        |c| c.increment(1),
    );
}

/// Records the size of one batch.
pub fn record_batch_size(queries: usize) {
    static H: OnceLock<Histogram> = OnceLock::new();
    with_kept(
        Some(&H),
        || metrics::histogram!("pedplan_batch_queries"),
        |h| h.record(queries as f64),
    );
}

/// Records the size of one micro-batch of lone policy plans.
pub fn record_policy_batch(queries: usize) {
    static H: OnceLock<Histogram> = OnceLock::new();
    with_kept(
        Some(&H),
        || metrics::histogram!("pedplan_policy_batch_queries"),
        |h| h.record(queries as f64),
    );
}

/// Records how many models the server loaded.
pub fn set_models_loaded(n: usize) {
    metrics::gauge!("pedplan_models_loaded").set(n as f64);
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::Method;

    #[test]
    fn labels_name_every_method_route_and_status_as_sent() {
        fn named(known: &'static [&'static str], value: &str) -> String {
            label(known, &known_index(known, value)).to_string()
        }
        assert_eq!(named(METHODS, Method::POST.as_str()), "POST");
        let odd = Method::from_bytes(b"PROPFIND").unwrap();
        assert_eq!(named(METHODS, odd.as_str()), "PROPFIND");
        assert_eq!(named(ROUTES, "/v1/plan/batch"), "/v1/plan/batch");
        assert_eq!(named(ROUTES, "/docs/{*rest}"), "/docs/{*rest}");
        for code in [200, 422, 503, 418, 299] {
            let status = axum::http::StatusCode::from_u16(code).unwrap();
            assert_eq!(named(STATUSES, status.as_str()), code.to_string());
        }
    }
}
