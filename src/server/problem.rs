//! Every error the server sends, from one place: [`ApiError`] becomes an RFC
//! 9457 `application/problem+json` body (the [`Problem`] of `error.rs`, the
//! same document the CLI prints) with `type`, `title`, `status`, `detail` and,
//! for bad fields, an `errors` list of JSON pointers. Each family of errors
//! has its own functions below, in the order of the policy.
//!
//! The policy:
//! - Bad input of any kind is the client's to fix and gets a 4xx that says how:
//!   unparsable JSON 400, wrong types/unknown or missing fields/out-of-range values
//!   422 (each naming the field as a JSON pointer; so is a batch with more
//!   optimiser queries than `--batch-optimizer-limit`), wrong content type or
//!   a compressed body 415, oversize body 413, unknown route 404, wrong method
//!   405, a missing or wrong access key 401.
//! - A policy request while no model is loaded is 503 (the server is not ready
//!   for it; `planner: optimizer` works), as is a request that runs out of time
//!   or finds the planning capacity in use (with `Retry-After`).
//! - Anything else is a 500 whose cause is logged, never shown to the client.
//!
//! The body extractors (`extract.rs`) reject with these errors too, so a bad
//! body has the same shape as every other error.

use std::time::Duration;

use axum::http::{HeaderValue, Method, StatusCode, Uri, header};
use axum::response::{IntoResponse, Response};

pub use crate::error::Problem;
use crate::error::{JsonError, ValidationError};
use crate::plan::{PlanError, PolicyError};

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

    /// The problem document of this error, made by the function of its family.
    pub fn problem(&self) -> Problem {
        match self {
            ApiError::Json(e) => Problem::bad_json(e),
            ApiError::Validation(v) => Problem::validation(v),
            ApiError::TooManyOptimizerQueries { got, limit } => {
                too_many_optimizer_queries(*got, *limit)
            }
            ApiError::UnsupportedMediaType { got } => unsupported_media_type(got.as_deref()),
            ApiError::UnsupportedEncoding { got } => unsupported_encoding(got),
            ApiError::PayloadTooLarge { limit } => payload_too_large(*limit),
            ApiError::UnreadableBody(why) => unreadable_body(why),
            ApiError::NotFound { path } => no_such_route(path),
            ApiError::MethodNotAllowed { method, path } => wrong_method(method, path),
            ApiError::NoModel => no_model(),
            ApiError::Timeout(limit) => timeout(*limit),
            ApiError::Overloaded { retry_after_s } => overloaded(*retry_after_s),
            ApiError::Unauthorized(why) => unauthorized(*why),
            ApiError::Internal(_) => internal(),
        }
    }
}

// Bad values: 422, each naming its field.

fn too_many_optimizer_queries(got: usize, limit: usize) -> Problem {
    Problem::validation(&ValidationError::single(
        "/queries",
        format!(
            "holds {got} queries with \"planner\": \"optimizer\"; at most {limit} are allowed per batch (--batch-optimizer-limit): split it into several requests"
        ),
    ))
}

// The body as sent: 415, 413, 400.

fn unsupported_media_type(got: Option<&str>) -> Problem {
    Problem::other(
        415,
        "/problems/unsupported-media-type",
        "The body must be JSON",
        match got {
            Some(ct) => format!(
                "the body was sent as {ct:?}; send it with the header Content-Type: application/json"
            ),
            None => "the request has no Content-Type; send the body with the header Content-Type: application/json".to_string(),
        },
    )
}

fn unsupported_encoding(got: &str) -> Problem {
    Problem::other(
        415,
        "/problems/unsupported-media-type",
        "The body must be sent uncompressed",
        format!(
            "the body was sent with Content-Encoding: {got}, which this server does not decode; send it uncompressed, without a Content-Encoding header"
        ),
    )
}

fn payload_too_large(limit: Option<usize>) -> Problem {
    Problem::other(
        413,
        "/problems/body-too-large",
        "The body is too large",
        match limit {
            Some(n) => format!(
                "the body is larger than this route's limit of {n} bytes; send less (split a batch into several requests) or raise the server's limit (--body-limit, --batch-body-limit)"
            ),
            None => "the body is larger than this route's limit; send less or raise the server's limit (--body-limit, --batch-body-limit)".to_string(),
        },
    )
}

fn unreadable_body(why: &str) -> Problem {
    Problem::other(
        400,
        "/problems/unreadable-body",
        "The body could not be read",
        format!("{why}; send the whole body again"),
    )
}

// Routing: 404, 405.

fn no_such_route(path: &str) -> Problem {
    Problem::other(
        404,
        "/problems/not-found",
        "No such route",
        format!("there is no route {path}; see GET /openapi.json or /docs for the API"),
    )
}

fn wrong_method(method: &Method, path: &str) -> Problem {
    Problem::other(
        405,
        "/problems/method-not-allowed",
        "Method not allowed",
        format!(
            "{path} does not accept {method}; the Allow header lists the methods it does accept"
        ),
    )
}

// Not now: 503, the server cannot take the request at the moment.

fn no_model() -> Problem {
    Problem::other(
        503,
        "/problems/no-model",
        "No policy model",
        PolicyError::NoModel.to_string(),
    )
}

fn timeout(limit: Duration) -> Problem {
    Problem::other(
        503,
        "/problems/timeout",
        "The request took too long",
        format!(
            "the request was not answered within the server's limit of {:.3} s; send fewer queries per request or use the faster policy planner",
            limit.as_secs_f64()
        ),
    )
}

fn overloaded(retry_after_s: u64) -> Problem {
    Problem::other(
        503,
        "/problems/overloaded",
        "The server is at capacity",
        format!(
            "the server's planning capacity is in use; retry after {retry_after_s} s (the Retry-After header), or send smaller batches"
        ),
    )
}

// Access: 401.

fn unauthorized(why: Unauthorized) -> Problem {
    Problem::other(
        401,
        "/problems/unauthorized",
        "An access key is required",
        match why {
            Unauthorized::Missing => {
                "this server requires an access key: send the header Authorization: Bearer <key>"
            }
            Unauthorized::Malformed => {
                "the Authorization header is not of the form Bearer <key>; send Authorization: Bearer <key>"
            }
            Unauthorized::Wrong => {
                "the access key is not valid on this server; send one of its keys as Authorization: Bearer <key>"
            }
        },
    )
}

// Server faults: 500, the cause logged, never sent.

fn internal() -> Problem {
    Problem::other(
        500,
        "/problems/internal",
        "Internal server error",
        "the server failed to answer this request; the cause is in its log under this request's x-request-id",
    )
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

#[cfg(test)]
mod tests {
    use super::*;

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
