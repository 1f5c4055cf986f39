//! Every error the server sends, from one place: [`ApiError`] becomes an RFC
//! 9457 `application/problem+json` body (the [`Problem`] of `error.rs`, the
//! same document the CLI prints) with `type`, `title`, `status`, `detail` and,
//! for bad fields, an `errors` list of JSON pointers.
//!
//! The policy:
//! - Bad input of any kind is the client's to fix and gets a 4xx that says how:
//!   unparsable JSON 400, wrong types/unknown or missing fields/out-of-range values
//!   422 (each naming the field as a JSON pointer), wrong content type 415,
//!   oversize body 413, unknown route 404, wrong method 405.
//! - A policy request while no model is loaded is 503 (the server is not ready
//!   for it; `planner: optimizer` works), as is a request that runs out of time.
//! - Anything else is a 500 whose cause is logged, never shown to the client.
//!
//! [`ApiJson`] replaces axum's `Json` extractor so that its rejections take the
//! same shape; it reads the body with the CLI's `from_json_slice`
//! (`serde_path_to_error`), so a type error deep inside a batch names
//! `/queries/17/obstacle/radius`.

use std::sync::Arc;
use std::time::Duration;

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::{HeaderValue, Method, StatusCode, Uri, header};
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;

use crate::api::from_json_slice;
pub use crate::error::Problem;
use crate::error::{JsonError, ValidationError};
use crate::plan::{PlanError, PolicyError};
use crate::server::state::AppState;

/// The media type of every error body.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// Everything a handler or extractor can fail with.
#[derive(Debug, Clone, PartialEq)]
pub enum ApiError {
    /// The body is not JSON, or a field has the wrong type, is missing or unknown.
    Json(JsonError),
    /// Well-formed JSON with out-of-range or inconsistent values.
    Validation(ValidationError),
    /// The body is not declared as JSON.
    UnsupportedMediaType { got: Option<String> },
    /// The body is compressed (`Content-Encoding` other than `identity`),
    /// which the server does not decode.
    UnsupportedEncoding { got: String },
    /// The body is larger than the route allows.
    PayloadTooLarge { limit: Option<usize> },
    /// The body could not be read (the client hung up, bad chunking, ...).
    UnreadableBody(String),
    /// No route has this path.
    NotFound { path: String },
    /// The route exists but not with this method.
    MethodNotAllowed { method: Method, path: String },
    /// A policy request while no policy model is loaded.
    NoModel,
    /// The request took longer than the configured limit.
    Timeout(Duration),
    /// The server's capacity is in use: try again after `retry_after_s` seconds.
    Overloaded { retry_after_s: u64 },
    /// More optimiser queries in one batch than `--batch-optimizer-limit`.
    TooManyOptimizerQueries { got: usize, limit: usize },
    /// An access key is required and was missing, malformed or wrong.
    Unauthorized(Unauthorized),
    /// A server fault; the message is logged, not sent.
    Internal(String),
}

impl ApiError {
    pub fn status(&self) -> StatusCode {
        StatusCode::from_u16(self.problem().status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR)
    }

    /// The problem document of this error.
    pub fn problem(&self) -> Problem {
        match self {
            ApiError::Json(e) => Problem::bad_json(e),
            ApiError::Validation(v) => Problem::validation(v),
            ApiError::UnsupportedMediaType { got } => Problem::other(
                415,
                "/problems/unsupported-media-type",
                "The body must be JSON",
                match got {
                    Some(ct) => format!(
                        "the body was sent as {ct:?}; send it with the header Content-Type: application/json"
                    ),
                    None => "the request has no Content-Type; send the body with the header Content-Type: application/json".to_string(),
                },
            ),
            ApiError::UnsupportedEncoding { got } => Problem::other(
                415,
                "/problems/unsupported-media-type",
                "The body must be sent uncompressed",
                format!(
                    "the body was sent with Content-Encoding: {got}, which this server does not decode; send it uncompressed, without a Content-Encoding header"
                ),
            ),
            ApiError::PayloadTooLarge { limit } => Problem::other(
                413,
                "/problems/body-too-large",
                "The body is too large",
                match limit {
                    Some(n) => format!(
                        "the body is larger than this route's limit of {n} bytes; send less (split a batch into several requests) or raise the server's limit (--body-limit, --batch-body-limit)"
                    ),
                    None => "the body is larger than this route's limit; send less or raise the server's limit (--body-limit, --batch-body-limit)".to_string(),
                },
            ),
            ApiError::UnreadableBody(why) => Problem::other(
                400,
                "/problems/unreadable-body",
                "The body could not be read",
                format!("{why}; send the whole body again"),
            ),
            ApiError::NotFound { path } => Problem::other(
                404,
                "/problems/not-found",
                "No such route",
                format!("there is no route {path}; see GET /openapi.json or /docs for the API"),
            ),
            ApiError::MethodNotAllowed { method, path } => Problem::other(
                405,
                "/problems/method-not-allowed",
                "Method not allowed",
                format!(
                    "{path} does not accept {method}; the Allow header lists the methods it does accept"
                ),
            ),
            ApiError::NoModel => Problem::other(
                503,
                "/problems/no-model",
                "No policy model",
                PolicyError::NoModel.to_string(),
            ),
            ApiError::Timeout(limit) => Problem::other(
                503,
                "/problems/timeout",
                "The request took too long",
                format!(
                    "the request was not answered within the server's limit of {:.3} s; send fewer queries per request or use the faster policy planner",
                    limit.as_secs_f64()
                ),
            ),
            ApiError::Overloaded { retry_after_s } => Problem::other(
                503,
                "/problems/overloaded",
                "The server is at capacity",
                format!(
                    "the server's planning capacity is in use; retry after {retry_after_s} s (the Retry-After header), or send smaller batches"
                ),
            ),
            ApiError::TooManyOptimizerQueries { got, limit } => {
                Problem::validation(&ValidationError::single(
                    "/queries",
                    format!(
                        "holds {got} queries with \"planner\": \"optimizer\"; at most {limit} are allowed per batch (--batch-optimizer-limit): split it into several requests"
                    ),
                ))
            }
            ApiError::Unauthorized(why) => Problem::other(
                401,
                "/problems/unauthorized",
                "An access key is required",
                match why {
                    Unauthorized::Missing => "this server requires an access key: send the header Authorization: Bearer <key>",
                    Unauthorized::Malformed => "the Authorization header is not of the form Bearer <key>; send Authorization: Bearer <key>",
                    Unauthorized::Wrong => "the access key is not valid on this server; send one of its keys as Authorization: Bearer <key>",
                },
            ),
            ApiError::Internal(_) => Problem::other(
                500,
                "/problems/internal",
                "Internal server error",
                "the server failed to answer this request; the cause is in its log under this request's x-request-id",
            ),
        }
    }
}

/// Why a request without a valid access key was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unauthorized {
    /// No `Authorization` header.
    Missing,
    /// An `Authorization` header that is not `Bearer <key>`.
    Malformed,
    /// A key that is not one of the server's.
    Wrong,
}

impl From<ValidationError> for ApiError {
    fn from(v: ValidationError) -> Self {
        ApiError::Validation(v)
    }
}

impl From<PlanError> for ApiError {
    fn from(e: PlanError) -> Self {
        match e {
            PlanError::Invalid(v) => ApiError::Validation(v),
            PlanError::Policy(PolicyError::NoModel) => ApiError::NoModel,
            PlanError::Policy(PolicyError::OutOfRange(v)) => ApiError::Validation(v),
            PlanError::Policy(e @ PolicyError::UnknownModel { .. }) => {
                ApiError::Validation(ValidationError::single("/model", e.to_string()))
            }
            PlanError::Policy(PolicyError::Runtime(why)) => {
                ApiError::Internal(format!("policy inference failed: {why}"))
            }
            // Only a request nobody waits for is cancelled; should one be
            // answered all the same, it ran out of time.
            PlanError::Cancelled => ApiError::Internal("planning was cancelled".into()),
        }
    }
}

/// Sends a problem document with its status.
pub fn problem_response(problem: &Problem) -> Response {
    let status = StatusCode::from_u16(problem.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
    let body = serde_json::to_vec(problem).unwrap_or_else(|_| b"{}".to_vec());
    (
        status,
        [(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON))],
        body,
    )
        .into_response()
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        if let ApiError::Internal(cause) = &self {
            tracing::error!(cause = %cause, "request failed");
        }
        let mut response = problem_response(&self.problem());
        match &self {
            ApiError::Overloaded { retry_after_s } => {
                response
                    .headers_mut()
                    .insert(header::RETRY_AFTER, HeaderValue::from(*retry_after_s));
            }
            ApiError::Unauthorized(why) => {
                response.headers_mut().insert(
                    header::WWW_AUTHENTICATE,
                    HeaderValue::from_static(match why {
                        Unauthorized::Missing => r#"Bearer realm="pedplan""#,
                        _ => r#"Bearer realm="pedplan", error="invalid_token""#,
                    }),
                );
            }
            // RFC 7694: the codings the server takes.
            ApiError::UnsupportedEncoding { .. } => {
                response.headers_mut().insert(
                    header::ACCEPT_ENCODING,
                    HeaderValue::from_static("identity"),
                );
            }
            _ => {}
        }
        response
    }
}

/// A fallback for unknown routes.
pub async fn not_found(uri: Uri) -> ApiError {
    ApiError::NotFound {
        path: uri.path().to_string(),
    }
}

/// A fallback for known routes asked with the wrong method.
pub async fn method_not_allowed(method: Method, uri: Uri) -> ApiError {
    ApiError::MethodNotAllowed {
        method,
        path: uri.path().to_string(),
    }
}

/// A JSON body of at most the server's `--body-limit`, read with
/// [`parse_json`]; its rejections are [`ApiError`]s.
#[derive(Debug, Clone)]
pub struct ApiJson<T>(pub T);

fn is_json_content_type(ct: &str) -> bool {
    let essence = ct.split(';').next().unwrap_or("").trim();
    let (kind, subtype) = essence.split_once('/').unwrap_or((essence, ""));
    kind.eq_ignore_ascii_case("application")
        && (subtype.eq_ignore_ascii_case("json")
            || subtype
                .get(subtype.len().saturating_sub(5)..)
                .is_some_and(|end| end.eq_ignore_ascii_case("+json")))
}

/// The raw bytes of a batch body declared as JSON, of at most the server's
/// `--batch-body-limit`, not yet parsed: batches are parsed on the blocking
/// pool.
#[derive(Debug, Clone)]
pub struct JsonBytes(pub Bytes);

/// The body of `req`, declared as JSON, read up to `limit` bytes: a larger
/// body is refused (413 naming the limit) as soon as the limit is passed,
/// not after it has all arrived.
async fn read_json_body(req: Request, limit: usize) -> Result<Bytes, ApiError> {
    let content_type = req.headers().get(header::CONTENT_TYPE);
    if !content_type
        .and_then(|v| std::str::from_utf8(v.as_bytes()).ok())
        .is_some_and(is_json_content_type)
    {
        return Err(ApiError::UnsupportedMediaType {
            got: content_type.map(|v| String::from_utf8_lossy(v.as_bytes()).into_owned()),
        });
    }
    // Compressed bytes are not JSON: say so rather than "malformed JSON".
    for coding in req.headers().get_all(header::CONTENT_ENCODING) {
        let coding = String::from_utf8_lossy(coding.as_bytes());
        if coding
            .split(',')
            .any(|c| !c.trim().is_empty() && !c.trim().eq_ignore_ascii_case("identity"))
        {
            return Err(ApiError::UnsupportedEncoding {
                got: coding.into_owned(),
            });
        }
    }
    axum::body::to_bytes(req.into_body(), limit)
        .await
        .map_err(|e| {
            let source = std::error::Error::source(&e);
            if source.is_some_and(|s| s.is::<http_body_util::LengthLimitError>()) {
                ApiError::PayloadTooLarge { limit: Some(limit) }
            } else {
                ApiError::UnreadableBody(format!(
                    "Failed to buffer the request body: {}",
                    source.map_or_else(|| e.to_string(), ToString::to_string)
                ))
            }
        })
}

impl FromRequest<Arc<AppState>> for JsonBytes {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &Arc<AppState>) -> Result<Self, ApiError> {
        read_json_body(req, state.batch_body_limit)
            .await
            .map(JsonBytes)
    }
}

impl JsonBytes {
    /// Parses the body as a `T`, naming the field of any error.
    pub fn parse<T: DeserializeOwned>(&self) -> Result<T, ApiError> {
        from_json_slice(&self.0).map_err(ApiError::Json)
    }
}

impl<T> FromRequest<Arc<AppState>> for ApiJson<T>
where
    T: DeserializeOwned,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &Arc<AppState>) -> Result<Self, ApiError> {
        let bytes = read_json_body(req, state.body_limit).await?;
        from_json_slice(&bytes).map(ApiJson).map_err(ApiError::Json)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_content_types_include_parameters_and_suffixes() {
        assert!(is_json_content_type("application/json; charset=utf-8"));
        assert!(is_json_content_type("Application/JSON"));
        assert!(is_json_content_type("application/merge-patch+json"));
        assert!(!is_json_content_type("text/plain"));
        assert!(!is_json_content_type("application/x-www-form-urlencoded"));
        assert!(is_json_content_type(" APPLICATION/Problem+JSON ;q=1"));
        assert!(!is_json_content_type("application/json-seq"));
        assert!(!is_json_content_type("application/+jsonx"));
        assert!(!is_json_content_type("text/json"));
        assert!(!is_json_content_type("json"));
        assert!(!is_json_content_type(""));
    }

    #[test]
    fn an_unknown_model_becomes_a_validation_error_on_the_model_field() {
        let e: ApiError = PlanError::Policy(PolicyError::UnknownModel {
            requested: "x".into(),
            available: vec!["default".into()],
        })
        .into();
        assert_eq!(e.status(), StatusCode::UNPROCESSABLE_ENTITY);
        assert_eq!(e.problem().errors[0].pointer, "/model");
    }

    #[test]
    fn client_faults_are_4xx_and_only_server_faults_are_5xx() {
        let client = [
            ApiError::Json(JsonError::Syntax("x".into())),
            ApiError::Validation(ValidationError::single("/a", "b")),
            ApiError::UnsupportedMediaType { got: None },
            ApiError::PayloadTooLarge { limit: Some(1) },
            ApiError::UnreadableBody("x".into()),
            ApiError::Unauthorized(Unauthorized::Malformed),
            ApiError::TooManyOptimizerQueries { got: 2, limit: 1 },
            ApiError::NotFound { path: "/x".into() },
            ApiError::MethodNotAllowed {
                method: Method::PUT,
                path: "/x".into(),
            },
        ];
        for e in client {
            assert!(e.status().is_client_error(), "{e:?}");
        }
        for e in [
            ApiError::NoModel,
            ApiError::Overloaded { retry_after_s: 1 },
            ApiError::Timeout(Duration::from_secs(1)),
            ApiError::Internal("x".into()),
        ] {
            assert!(e.status().is_server_error(), "{e:?}");
        }
    }
}
