//! Every error the server sends, from one place: [`ApiError`] becomes an RFC
//! 9457 `application/problem+json` body ([`Problem`]) with `type`, `title`,
//! `status`, `detail` and, for bad fields, an `errors` list of JSON pointers.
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
//! same shape, and [`parse_json`] uses `serde_path_to_error` so that a type error
//! deep inside a batch names `/queries/17/obstacle/radius`.

use std::time::Duration;

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::{HeaderValue, Method, StatusCode, Uri, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use serde::de::DeserializeOwned;
use utoipa::ToSchema;

use crate::error::{FieldError, ValidationError};
use crate::plan::{PlanError, PolicyError};

/// The media type of every error body.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// An RFC 9457 problem document.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[schema(example = json!({
    "type": "urn:pedplan:problem:validation",
    "title": "The request has invalid fields",
    "status": 422,
    "detail": "1 field is invalid; fix each one listed under `errors`",
    "errors": [{"pointer": "/obstacle/radius", "message": "must be between 0.5 and 2 (metres); got 3"}]
}))]
pub struct Problem {
    /// A URI naming the kind of problem (`urn:pedplan:problem:<kind>`).
    #[serde(rename = "type")]
    #[schema(example = "urn:pedplan:problem:validation")]
    pub type_: String,
    /// A short summary of the kind of problem.
    pub title: String,
    /// The HTTP status code, repeated.
    #[schema(example = 422)]
    pub status: u16,
    /// What went wrong in this request and how to fix it.
    pub detail: String,
    /// For invalid fields: each one with its JSON pointer and what to do.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<FieldError>,
}

/// Everything a handler or extractor can fail with.
#[derive(Debug, Clone, PartialEq)]
pub enum ApiError {
    /// The body is not JSON (or not one JSON value); `pointer` says how far parsing got.
    MalformedJson { pointer: String, message: String },
    /// Well-formed JSON with wrong, missing, unknown or out-of-range fields.
    Validation(ValidationError),
    /// The body is not declared as JSON.
    UnsupportedMediaType { got: Option<String> },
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
    /// A server fault; the message is logged, not sent.
    Internal(String),
}

/// The RFC 9457 `type` of each kind of problem.
fn problem_type(kind: &str) -> String {
    format!("urn:pedplan:problem:{kind}")
}

impl ApiError {
    pub fn status(&self) -> StatusCode {
        match self {
            ApiError::MalformedJson { .. } | ApiError::UnreadableBody(_) => StatusCode::BAD_REQUEST,
            ApiError::Validation(_) => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::UnsupportedMediaType { .. } => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::PayloadTooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::NotFound { .. } => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed { .. } => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::NoModel | ApiError::Timeout(_) => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    /// The problem document of this error.
    pub fn problem(&self) -> Problem {
        let status = self.status().as_u16();
        let (kind, title, detail, errors) = match self {
            ApiError::MalformedJson { pointer, message } => (
                "malformed-json",
                "The body is not valid JSON",
                format!("{message}; send one JSON object as the body"),
                vec![FieldError {
                    pointer: pointer.clone(),
                    message: message.clone(),
                }],
            ),
            ApiError::Validation(v) => (
                "validation",
                "The request has invalid fields",
                match v.errors.len() {
                    1 => format!("{}: {}", v.errors[0].pointer, v.errors[0].message),
                    n => format!("{n} fields are invalid; fix each one listed under `errors`"),
                },
                v.errors.clone(),
            ),
            ApiError::UnsupportedMediaType { got } => (
                "unsupported-media-type",
                "The body must be JSON",
                match got {
                    Some(ct) => format!(
                        "the body was sent as {ct:?}; send it with the header Content-Type: application/json"
                    ),
                    None => "the request has no Content-Type; send the body with the header Content-Type: application/json".to_string(),
                },
                Vec::new(),
            ),
            ApiError::PayloadTooLarge { limit } => (
                "body-too-large",
                "The body is too large",
                match limit {
                    Some(n) => format!(
                        "the body is larger than this route's limit of {n} bytes; send less (split a batch into several requests) or raise the server's body limit"
                    ),
                    None => "the body is larger than this route's limit; send less or raise the server's body limit".to_string(),
                },
                Vec::new(),
            ),
            ApiError::UnreadableBody(why) => (
                "unreadable-body",
                "The body could not be read",
                format!("{why}; send the whole body again"),
                Vec::new(),
            ),
            ApiError::NotFound { path } => (
                "not-found",
                "No such route",
                format!("there is no route {path}; see GET /openapi.json or /docs for the API"),
                Vec::new(),
            ),
            ApiError::MethodNotAllowed { method, path } => (
                "method-not-allowed",
                "Method not allowed",
                format!(
                    "{path} does not accept {method}; the Allow header lists the methods it does accept"
                ),
                Vec::new(),
            ),
            ApiError::NoModel => (
                "no-model",
                "No policy model is loaded",
                PolicyError::NoModel.to_string(),
                Vec::new(),
            ),
            ApiError::Timeout(limit) => (
                "timeout",
                "The request took too long",
                format!(
                    "the request was not answered within the server's limit of {:.3} s; send fewer queries per request or use the faster policy planner",
                    limit.as_secs_f64()
                ),
                Vec::new(),
            ),
            ApiError::Internal(_) => (
                "internal",
                "Internal server error",
                "the server failed to answer this request; the cause is in its log under this request's x-request-id".to_string(),
                Vec::new(),
            ),
        };
        Problem {
            type_: problem_type(kind),
            title: title.to_string(),
            status,
            detail,
            errors,
        }
    }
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
        problem_response(&self.problem())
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

/// The body limit of a route, put in the request's extensions beside axum's
/// `DefaultBodyLimit` so that the 413 can say how large a body may be.
#[derive(Debug, Clone, Copy)]
pub struct BodyLimit(pub usize);

/// A JSON body, read with [`parse_json`]; its rejections are [`ApiError`]s.
#[derive(Debug, Clone)]
pub struct ApiJson<T>(pub T);

fn is_json_content_type(ct: &str) -> bool {
    let essence = ct
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    essence == "application/json"
        || (essence.starts_with("application/") && essence.ends_with("+json"))
}

impl<S, T> FromRequest<S> for ApiJson<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        let content_type = req
            .headers()
            .get(header::CONTENT_TYPE)
            .map(|v| String::from_utf8_lossy(v.as_bytes()).into_owned());
        match &content_type {
            Some(ct) if is_json_content_type(ct) => {}
            _ => return Err(ApiError::UnsupportedMediaType { got: content_type }),
        }
        let limit = req.extensions().get::<BodyLimit>().map(|l| l.0);
        let bytes = Bytes::from_request(req, state).await.map_err(|rejection| {
            if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::PayloadTooLarge { limit }
            } else {
                ApiError::UnreadableBody(rejection.body_text())
            }
        })?;
        parse_json(&bytes).map(ApiJson)
    }
}

/// RFC 6901: `~` → `~0`, `/` → `~1`.
fn escape_pointer_token(token: &str) -> String {
    token.replace('~', "~0").replace('/', "~1")
}

/// The JSON pointer of a `serde_path_to_error` path.
fn pointer_of(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for segment in path.iter() {
        match segment {
            Segment::Seq { index } => out.push_str(&format!("/{index}")),
            Segment::Map { key } | Segment::Enum { variant: key } => {
                out.push('/');
                out.push_str(&escape_pointer_token(key));
            }
            Segment::Unknown => {}
        }
    }
    out
}

/// The field named in serde's "unknown field `x`" / "missing field `x`" messages;
/// a missing field is reported at the enclosing object rather than at the field.
fn named_field(message: &str) -> Option<&str> {
    for lead in ["unknown field `", "missing field `"] {
        if let Some(rest) = message.strip_prefix(lead) {
            return rest.split('`').next();
        }
    }
    None
}

/// Reads one JSON value of type `T`; every failure names where it happened.
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let mut pointer = pointer_of(e.path());
        let inner = e.into_inner();
        let message = inner.to_string();
        use serde_json::error::Category;
        match inner.classify() {
            Category::Data => {
                if let Some(field) = named_field(&message) {
                    let token = format!("/{}", escape_pointer_token(field));
                    if !pointer.ends_with(&token) {
                        pointer.push_str(&token);
                    }
                }
                ApiError::Validation(ValidationError::single(pointer, message))
            }
            Category::Syntax | Category::Eof | Category::Io => {
                let message = if bytes.iter().all(u8::is_ascii_whitespace) {
                    "the body is empty".to_string()
                } else if message.starts_with("number out of range") {
                    format!("{message}: numbers must be finite and fit in a 64-bit float")
                } else {
                    message
                };
                ApiError::MalformedJson { pointer, message }
            }
        }
    })?;
    de.end().map_err(|e| ApiError::MalformedJson {
        pointer: String::new(),
        message: format!("unexpected data after the JSON value: {e}"),
    })?;
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::api::{BatchRequest, PlanRequest};

    fn err<T: DeserializeOwned + std::fmt::Debug>(json: &str) -> ApiError {
        parse_json::<T>(json.as_bytes()).unwrap_err()
    }

    fn first_pointer(e: &ApiError) -> String {
        e.problem().errors[0].pointer.clone()
    }

    #[test]
    fn a_wrong_type_deep_in_a_batch_names_the_query_and_the_field() {
        let e = err::<BatchRequest>(
            r#"{"queries":[{"start":{"x":0},"goal":{"x":0}},{"start":{"x":0},"goal":{"x":"left"}}]}"#,
        );
        assert_eq!(e.status(), StatusCode::UNPROCESSABLE_ENTITY);
        assert_eq!(first_pointer(&e), "/queries/1/goal/x");
    }

    #[test]
    fn unknown_and_missing_fields_point_at_the_field_itself() {
        let e = err::<PlanRequest>(r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[]}"#);
        assert_eq!(first_pointer(&e), "/obstacles");
        let e = err::<PlanRequest>(r#"{"start":{"x":0}}"#);
        assert_eq!(first_pointer(&e), "/goal");
        assert_eq!(e.status(), StatusCode::UNPROCESSABLE_ENTITY);
    }

    #[test]
    fn a_number_too_large_for_a_float_is_refused_naming_the_field() {
        let e = err::<PlanRequest>(r#"{"start":{"x":1e999},"goal":{"x":0}}"#);
        assert_eq!(e.status(), StatusCode::BAD_REQUEST);
        assert_eq!(first_pointer(&e), "/start/x");
        assert!(e.problem().detail.contains("finite"), "{:?}", e.problem());
    }

    #[test]
    fn broken_empty_and_trailing_json_are_bad_requests() {
        for body in [
            r#"{"start":"#,
            "",
            "   ",
            r#"{"start":{"x":0},"goal":{"x":0}} x"#,
            "NaN",
        ] {
            let e = err::<PlanRequest>(body);
            assert_eq!(e.status(), StatusCode::BAD_REQUEST, "{body:?}");
        }
    }

    #[test]
    fn pointer_tokens_are_escaped_as_rfc_6901_says() {
        assert_eq!(escape_pointer_token("a/b~c"), "a~1b~0c");
    }

    #[test]
    fn json_content_types_include_parameters_and_suffixes() {
        assert!(is_json_content_type("application/json; charset=utf-8"));
        assert!(is_json_content_type("Application/JSON"));
        assert!(is_json_content_type("application/merge-patch+json"));
        assert!(!is_json_content_type("text/plain"));
        assert!(!is_json_content_type("application/x-www-form-urlencoded"));
    }

    #[test]
    fn an_unknown_model_becomes_a_validation_error_on_the_model_field() {
        let e: ApiError = PlanError::Policy(PolicyError::UnknownModel {
            requested: "x".into(),
            available: vec!["default".into()],
        })
        .into();
        assert_eq!(e.status(), StatusCode::UNPROCESSABLE_ENTITY);
        assert_eq!(first_pointer(&e), "/model");
    }
}
