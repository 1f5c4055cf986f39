//! The request-body extractors: [`ApiJson`] (a parsed JSON body) and
//! [`JsonBytes`] (a batch body's bytes, parsed later on the blocking pool).
//!
//! They replace axum's `Json` extractor so that their rejections are
//! [`ApiError`]s and take the shape of every other error; each reads the
//! body limit of its route from the [`AppState`]. A body is parsed with the
//! CLI's `from_json_slice` (`serde_path_to_error`), so a type error deep
//! inside a batch names `/queries/17/obstacle/radius`.

use std::sync::Arc;

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::header;
use serde::de::DeserializeOwned;

use super::problem::ApiError;
use super::state::AppState;
use crate::api::from_json_slice;

/// A JSON body of at most the server's `--body-limit`, parsed into a `T`;
/// its rejections are [`ApiError`]s.
#[derive(Debug, Clone)]
pub struct ApiJson<T>(pub T);

/// The raw bytes of a batch body declared as JSON, of at most the server's
/// `--batch-body-limit`, not yet parsed: batches are parsed on the blocking
/// pool.
#[derive(Debug, Clone)]
pub struct JsonBytes(pub Bytes);

/// Whether the `Content-Type` `ct` declares JSON: `application/json` or
/// any `application/*+json`, whatever its parameters and case.
fn is_json_content_type(ct: &str) -> bool {
    let essence = ct.split(';').next().unwrap_or("").trim();
    let (kind, subtype) = essence.split_once('/').unwrap_or((essence, ""));
    kind.eq_ignore_ascii_case("application")
        && (subtype.eq_ignore_ascii_case("json")
            || subtype
                .get(subtype.len().saturating_sub(5)..)
                .is_some_and(|end| end.eq_ignore_ascii_case("+json")))
}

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
}
