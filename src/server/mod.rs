//! The HTTP service (`pedplan serve`): the v1 API of docs/model.md §11 on axum + tokio.
//!
//! Design (after zero-to-production's `startup.rs` and mini-redis):
//! [`Application::build`] loads the models, binds the listener and builds the
//! router; [`Application::port`] tells a test which port it got (tests bind
//! `127.0.0.1:0`); [`Application::run_until_stopped`] serves until SIGTERM or
//! ctrl-c and then finishes the requests in flight. Production and tests start
//! the server the same way (tests stop it with [`Application::run_until`]).
//! [`router`] is the whole service as one `Router`; [`listener::serve`] hands
//! it each request of each connection.
//!
//! Modules:
//! - [`config`] — flags and environment variables.
//! - [`listener`] — the accept loop: header and idle timeouts, connection cap.
//! - [`auth`] — optional access keys (401 before the body is read).
//! - [`extract`] — the body extractors: content type, encoding and size
//!   checks, JSON read with a pointer to any bad field.
//! - [`admission`] — admission control by cost (503 overloaded past capacity).
//! - [`state`] — what handlers share: the policy models, the micro-batcher,
//!   the limits and the admission control.
//! - [`routes`] — the handlers, each with its OpenAPI annotation.
//! - [`batcher`] — micro-batching of lone policy plans into shared inferences.
//! - [`batch`] — a batch's answer, planned chunk by chunk, sent whole or streamed.
//! - [`problem`] — every error as `application/problem+json`.
//! - [`metrics`] — Prometheus counters and histograms, planned queries among them.
//! - [`openapi`] — the OpenAPI 3.1 document.
//! - [`viewer`] — the built-in path viewer page at `/`.
//!
//! The layers, outermost first: request id (accept `x-request-id` or make a
//! UUID) → one tracing span per request carrying it → echo the id back →
//! catch panics (a 500 problem, never a dropped connection) → metrics → CORS
//! (when configured) → request timeout, which also turns any bare error
//! status from within into a problem → access keys (when configured) →
//! routes (each tagged with its route template for the metrics, each body
//! extractor with its route's limit).

pub mod admission;
pub mod auth;
pub mod batch;
pub mod batcher;
pub mod config;
pub mod extract;
pub mod listener;
pub mod metrics;
pub mod openapi;
pub mod problem;
pub mod routes;
pub mod state;
pub mod viewer;

use std::future::Future;
use std::io::{Read, Write};
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, TcpStream};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use axum::Router;
use axum::extract::{Request, State};
use axum::http::{HeaderValue, Method, StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use tower::ServiceBuilder;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::cors::{AllowOrigin, Any, CorsLayer};
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::trace::{DefaultOnFailure, DefaultOnResponse, TraceLayer};
use tracing::Level;
use utoipa_swagger_ui::SwaggerUi;

use self::config::{HealthcheckArgs, LogFormat, ServeArgs};
use self::problem::{ApiError, PROBLEM_JSON, Problem, problem_response};
use self::state::{AppState, PolicyModels};
use crate::policy::runtime::{PolicyRuntime, RuntimeConfig};

/// The limits and options the router is built with (from [`ServeArgs`]).
#[derive(Debug, Clone)]
pub struct RouterSettings {
    pub body_limit: usize,
    pub batch_body_limit: usize,
    pub request_timeout: Duration,
    pub cors_origins: Vec<String>,
    /// With keys, every `/v1/*` request needs one of them.
    pub api_keys: Option<auth::ApiKeys>,
}

impl RouterSettings {
    /// The settings of `args`; reads the access keys file if one is named.
    pub fn from_args(a: &ServeArgs) -> anyhow::Result<Self> {
        Ok(RouterSettings {
            body_limit: a.body_limit,
            batch_body_limit: a.batch_body_limit,
            request_timeout: a.request_timeout,
            cors_origins: a.cors_origins.clone(),
            api_keys: a
                .api_keys_file
                .as_deref()
                .map(auth::ApiKeys::load)
                .transpose()?,
        })
    }
}

fn cors_layer(origins: &[String]) -> anyhow::Result<Option<CorsLayer>> {
    let origins: Vec<&str> = origins
        .iter()
        .map(|o| o.trim())
        .filter(|o| !o.is_empty())
        .collect();
    if origins.is_empty() {
        return Ok(None);
    }
    let allow = if origins.contains(&"*") {
        AllowOrigin::from(Any)
    } else {
        let values = origins
            .iter()
            .map(|o| {
                HeaderValue::from_str(o).with_context(|| {
                    format!("CORS origin {o:?} is not a valid header value; write e.g. https://example.org")
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        AllowOrigin::list(values)
    };
    Ok(Some(
        CorsLayer::new()
            .allow_origin(allow)
            .allow_methods([axum::http::Method::GET, axum::http::Method::POST])
            .allow_headers([
                header::CONTENT_TYPE,
                header::AUTHORIZATION,
                "x-request-id".parse().expect("static header name"),
            ])
            .expose_headers(["x-request-id".parse().expect("static header name")]),
    ))
}

/// The layer inside CORS (and outside the access keys): answers 503 when
/// the request takes longer than `limit`, and gives every error the same
/// shape ([`problem_for_bare_errors`]).
async fn limit_time_and_shape_errors(
    State(limit): State<Duration>,
    req: Request,
    next: Next,
) -> Response {
    let uri = req.uri().clone();
    let method = req.method().clone();
    match tokio::time::timeout(limit, next.run(req)).await {
        Ok(response) => problem_for_bare_errors(&method, uri.path(), response),
        Err(_) => ApiError::Timeout(limit).into_response(),
    }
}

/// Turns an error status without a problem body (from a layer or a library
/// route) into a problem document, so that every error has the same shape.
fn problem_for_bare_errors(method: &Method, path: &str, response: Response) -> Response {
    let status = response.status();
    if !(status.is_client_error() || status.is_server_error()) {
        return response;
    }
    let is_problem = response
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|ct| ct.as_bytes().starts_with(PROBLEM_JSON.as_bytes()));
    if is_problem {
        return response;
    }
    let problem = match status {
        StatusCode::NOT_FOUND => ApiError::NotFound {
            path: path.to_string(),
        }
        .problem(),
        StatusCode::METHOD_NOT_ALLOWED => ApiError::MethodNotAllowed {
            method: method.clone(),
            path: path.to_string(),
        }
        .problem(),
        StatusCode::PAYLOAD_TOO_LARGE => ApiError::PayloadTooLarge { limit: None }.problem(),
        StatusCode::UNSUPPORTED_MEDIA_TYPE => {
            ApiError::UnsupportedMediaType { got: None }.problem()
        }
        s => Problem::other(
            s.as_u16(),
            "about:blank",
            s.canonical_reason().unwrap_or("Error"),
            format!("{method} {path} failed with status {}", s.as_u16()),
        ),
    };
    let (mut parts, _) = response.into_parts();
    let fresh = problem_response(&problem);
    parts.headers.remove(header::CONTENT_LENGTH);
    parts
        .headers
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
    Response::from_parts(parts, fresh.into_body())
}

fn panic_response(err: Box<dyn std::any::Any + Send + 'static>) -> Response {
    let what = err
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| err.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "unknown panic".to_string());
    ApiError::Internal(format!("handler panicked: {what}")).into_response()
}

/// The whole service as one `Router`: routes, fallbacks and layers.
pub fn router(state: AppState, settings: &RouterSettings) -> anyhow::Result<Router> {
    let routes = Router::new()
        .route("/", get(viewer::page))
        // Each body extractor reads its own limit from the state
        // (`extract::ApiJson`, `extract::JsonBytes`).
        .route("/v1/plan", post(routes::plan))
        .route("/v1/plan/batch", post(routes::plan_batch_route))
        .route("/v1/evaluate", post(routes::evaluate_route))
        .route("/v1/personalities", get(routes::personalities))
        .route("/v1/models", get(routes::models))
        .route("/healthz", get(routes::healthz))
        .route("/readyz", get(routes::readyz))
        .route("/metrics", get(routes::metrics_text))
        .merge(SwaggerUi::new("/docs").url("/openapi.json", openapi::document().clone()))
        .route_layer(middleware::from_fn(metrics::tag_route))
        .method_not_allowed_fallback(problem::method_not_allowed)
        .fallback(problem::not_found)
        .with_state(Arc::new(state));

    let layers = ServiceBuilder::new()
        .layer(SetRequestIdLayer::x_request_id(MakeRequestUuid))
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(|req: &Request| {
                    let request_id = req
                        .headers()
                        .get("x-request-id")
                        .and_then(|v| v.to_str().ok())
                        .unwrap_or("-");
                    tracing::info_span!(
                        "request",
                        request_id = %request_id,
                        method = %req.method(),
                        path = %req.uri().path(),
                    )
                })
                .on_request(())
                .on_response(DefaultOnResponse::new().level(Level::DEBUG))
                .on_failure(DefaultOnFailure::new().level(Level::WARN)),
        )
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(CatchPanicLayer::custom(panic_response))
        .layer(middleware::from_fn(metrics::track))
        .option_layer(cors_layer(&settings.cors_origins)?)
        .layer(middleware::from_fn_with_state(
            settings.request_timeout,
            limit_time_and_shape_errors,
        ))
        .option_layer(
            settings
                .api_keys
                .clone()
                .map(|keys| middleware::from_fn_with_state(keys, auth::require_key)),
        );
    Ok(routes.layer(layers))
}

/// Loads every model of the models folder through ONNX Runtime (file IO and
/// session creation, so on the blocking pool). A broken library or model is
/// an error naming the file and the fix; an empty folder is a server that
/// starts but is not ready.
async fn load_models(args: &ServeArgs) -> anyhow::Result<PolicyModels> {
    let mut config = RuntimeConfig::new(&args.models);
    config.ort_library = args.ort_library.clone();
    config.default_model = args.default_model.clone();
    if let Some(n) = args.sessions {
        anyhow::ensure!(n >= 1, "--sessions (PEDPLAN_SESSIONS) must be at least 1");
        config.sessions = n;
    }
    let runtime = tokio::task::spawn_blocking(move || PolicyRuntime::load(&config))
        .await
        .context("loading the models failed")?
        .context("cannot start: the policy models could not be loaded")?;
    if runtime.is_empty() {
        tracing::warn!(
            models = %args.models.display(),
            "no policy model in the models folder: /readyz answers 503 and policy requests 503 until one is added (the optimizer and the SFM work)"
        );
    } else {
        tracing::info!(
            models = ?runtime.ids(),
            default_model = ?runtime.default_model(),
            ort_library = ?runtime.ort_library(),
            "policy models loaded"
        );
    }
    Ok(PolicyModels::from_runtime(runtime))
}

/// A bound, ready-to-run server.
pub struct Application {
    listener: tokio::net::TcpListener,
    router: Router,
    local_addr: SocketAddr,
    limits: listener::ConnectionLimits,
}

impl Application {
    /// Loads the models of `args.models` and binds `args.addr`. Fails at once,
    /// with a message naming the fix, when ONNX Runtime or a model is broken or
    /// the address cannot be bound.
    pub async fn build(args: &ServeArgs) -> anyhow::Result<Self> {
        let models = load_models(args).await?;
        Self::build_with(args, models).await
    }

    /// As [`Application::build`], with the policy models given (for tests and
    /// embedders that bring their own planner).
    pub async fn build_with(args: &ServeArgs, policy: PolicyModels) -> anyhow::Result<Self> {
        // Read first: a broken keys file stops startup before anything else.
        let settings = RouterSettings::from_args(args)?;
        if let Some(keys) = &settings.api_keys {
            tracing::info!(keys = keys.len(), "access keys required on /v1");
        }
        let _ = metrics::handle();
        metrics::set_models_loaded(policy.listing.models.len());
        let batcher = match &policy.planner {
            Some(planner) => Some(Arc::new(
                batcher::PolicyBatcher::start(planner.clone())
                    .context("cannot start the policy batching thread")?,
            )),
            None => None,
        };
        anyhow::ensure!(
            args.batch_limit >= 1,
            "--batch-limit (PEDPLAN_BATCH_LIMIT) must be at least 1"
        );
        let admission =
            admission::Admission::for_limits(args.batch_limit, args.batch_optimizer_limit);
        let state = AppState {
            policy,
            batcher,
            body_limit: settings.body_limit,
            batch_body_limit: settings.batch_body_limit,
            batch_limit: args.batch_limit,
            batch_optimizer_limit: args.batch_optimizer_limit,
            admission,
            stream_stall_limit: args.request_timeout,
        };
        let router = router(state, &settings)?;
        listener::raise_open_file_limit(args.max_connections);
        let listener = tokio::net::TcpListener::bind(args.addr)
            .await
            .with_context(|| {
                format!(
                    "cannot listen on {}; pick another address with --addr or PEDPLAN_ADDR",
                    args.addr
                )
            })?;
        let local_addr = listener.local_addr()?;
        Ok(Application {
            listener,
            router,
            local_addr,
            limits: listener::ConnectionLimits {
                header_timeout: args.header_timeout,
                idle_timeout: args.idle_timeout,
                max_connections: args.max_connections,
            },
        })
    }

    /// The port actually bound (useful with port 0).
    pub fn port(&self) -> u16 {
        self.local_addr.port()
    }

    /// The address actually bound.
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// Serves until SIGTERM or ctrl-c, then finishes the requests in flight.
    pub async fn run_until_stopped(self) -> std::io::Result<()> {
        self.run_until(shutdown_signal()).await
    }

    /// Serves until `shutdown` resolves, then stops accepting connections,
    /// finishes the requests in flight and returns.
    pub async fn run_until(
        self,
        shutdown: impl Future<Output = ()> + Send + 'static,
    ) -> std::io::Result<()> {
        let upkeep = metrics::spawn_upkeep(metrics::handle());
        let result = listener::serve(self.listener, self.router, self.limits, shutdown).await;
        upkeep.abort();
        result
    }
}

/// Resolves on SIGTERM or ctrl-c.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        if let Err(e) = tokio::signal::ctrl_c().await {
            tracing::error!("cannot listen for ctrl-c: {e}");
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(e) => {
                tracing::error!("cannot listen for SIGTERM: {e}");
                std::future::pending::<()>().await;
            }
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = terminate => {},
    }
    tracing::info!("shutting down: finishing the requests in flight");
}

fn init_tracing(format: LogFormat) {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    // Colours only for a person at a terminal: a log file or a container's
    // log collector gets plain text, not escape codes.
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(std::io::stderr);
    let _ = match format {
        LogFormat::Text => builder.try_init(),
        LogFormat::Json => builder.json().flatten_event(true).try_init(),
    };
}

/// `pedplan serve`: logs, models, listener, then serve until stopped.
pub fn serve(args: ServeArgs) -> anyhow::Result<()> {
    init_tracing(args.log_format);
    // The blocking pool runs CPU-bound work (optimiser queries, batches): more
    // threads than a few per core only add memory (a stack and a malloc arena
    // each) and switching, so it is capped and further work waits its turn
    // (within the request timeout) instead of tokio's default of 512 threads.
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .max_blocking_threads(4 * crate::plan::cpu_count())
        .thread_name("pedplan-worker")
        .build()
        .context("cannot start the tokio runtime")?;
    runtime.block_on(async move {
        let app = Application::build(&args).await?;
        tracing::info!(addr = %app.local_addr(), "listening");
        app.run_until_stopped().await.context("the server failed")
    })
}

/// `pedplan healthcheck`: `GET /healthz` on a running server, `Ok` on 200.
/// Plain std networking, so the container image needs no curl.
pub fn healthcheck(args: &HealthcheckArgs) -> anyhow::Result<()> {
    let mut addr = args.addr;
    if addr.ip().is_unspecified() {
        addr.set_ip(match addr.ip() {
            IpAddr::V4(_) => IpAddr::V4(Ipv4Addr::LOCALHOST),
            IpAddr::V6(_) => IpAddr::V6(Ipv6Addr::LOCALHOST),
        });
    }
    let mut stream = TcpStream::connect_timeout(&addr, args.timeout)
        .with_context(|| format!("cannot connect to {addr}; is `pedplan serve` running there?"))?;
    stream.set_read_timeout(Some(args.timeout))?;
    stream.set_write_timeout(Some(args.timeout))?;
    write!(
        stream,
        "GET /healthz HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )?;
    let mut reply = Vec::new();
    stream
        .read_to_end(&mut reply)
        .with_context(|| format!("no answer from {addr} within {:?}", args.timeout))?;
    let reply = String::from_utf8_lossy(&reply);
    let status_line = reply.lines().next().unwrap_or("");
    if status_line.split_whitespace().nth(1) == Some("200") {
        Ok(())
    } else {
        anyhow::bail!("GET /healthz on {addr} answered {status_line:?}")
    }
}
