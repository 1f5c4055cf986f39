//! Optional access keys (docs/model.md §11.6): with `--api-keys-file`, every `/v1/*`
//! request needs `Authorization: Bearer <key>`.
//!
//! - The file holds one key a line; surrounding whitespace and CR are
//!   trimmed, blank lines and lines starting with `#` are skipped. A file
//!   that is missing, unreadable or holds no key stops startup with a
//!   message naming it.
//! - The check runs as middleware before any extractor, so a request
//!   without a valid key is answered 401 before its body is read. CORS
//!   preflights (`OPTIONS`) pass unchecked (the CORS layer outside answers
//!   them as it would without keys), as do the open routes (`/healthz`,
//!   `/readyz`, `/metrics`, `/openapi.json`, `/docs`, `/`).
//! - Keys are kept only as SHA-256 digests and compared in constant time
//!   (`subtle`) against every digest, so neither the time taken nor the
//!   length of a guess tells anything about the keys. They never reach a
//!   log line or a metric: the request span records method and path only.

use std::path::Path;
use std::sync::Arc;

use anyhow::Context;
use axum::extract::{Request, State};
use axum::http::{Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use sha2::{Digest, Sha256};
use subtle::ConstantTimeEq;

use super::problem::{ApiError, Unauthorized};

/// The server's access keys, as digests.
#[derive(Clone)]
pub struct ApiKeys {
    digests: Arc<Vec<[u8; 32]>>,
}

impl std::fmt::Debug for ApiKeys {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ApiKeys({} keys)", self.digests.len())
    }
}

fn digest(key: &[u8]) -> [u8; 32] {
    Sha256::digest(key).into()
}

/// The keys of a keys file's text: one a line, trimmed; blank and `#` lines skipped.
pub fn parse_keys(text: &str) -> Vec<&str> {
    text.lines()
        .map(|l| l.trim_matches(|c: char| c.is_whitespace() || c == '\r'))
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect()
}

impl ApiKeys {
    /// The keys of `text` (see [`parse_keys`]); `None` when it holds none.
    pub fn from_text(text: &str) -> Option<Self> {
        let digests: Vec<[u8; 32]> = parse_keys(text)
            .into_iter()
            .map(|k| digest(k.as_bytes()))
            .collect();
        (!digests.is_empty()).then(|| ApiKeys {
            digests: Arc::new(digests),
        })
    }

    /// Reads the keys file; an error names it and says what is wrong.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| {
            format!(
                "cannot read the access keys file {} (--api-keys-file, PEDPLAN_API_KEYS_FILE)",
                path.display()
            )
        })?;
        Self::from_text(&text).with_context(|| {
            format!(
                "the access keys file {} holds no key; write one key a line (lines starting with # are comments)",
                path.display()
            )
        })
    }

    /// How many keys there are.
    pub fn len(&self) -> usize {
        self.digests.len()
    }

    pub fn is_empty(&self) -> bool {
        self.digests.is_empty()
    }

    /// Whether `key` is one of the keys, in time independent of which keys
    /// there are and of how much of `key` matches.
    pub fn allows(&self, key: &[u8]) -> bool {
        let d = digest(key);
        let mut found = subtle::Choice::from(0u8);
        for k in self.digests.iter() {
            found |= k.ct_eq(&d);
        }
        found.into()
    }

    /// Checks a request's `Authorization` header value.
    pub fn check(&self, authorization: Option<&[u8]>) -> Result<(), Unauthorized> {
        let value = authorization.ok_or(Unauthorized::Missing)?;
        let (scheme, token) = match value.iter().position(|&b| b == b' ') {
            Some(i) => (&value[..i], &value[i + 1..]),
            None => return Err(Unauthorized::Malformed),
        };
        let token = token.trim_ascii();
        if !scheme.eq_ignore_ascii_case(b"bearer") || token.is_empty() {
            return Err(Unauthorized::Malformed);
        }
        if self.allows(token) {
            Ok(())
        } else {
            Err(Unauthorized::Wrong)
        }
    }
}

/// Whether `path` needs a key: the `/v1` API; every other route stays open.
pub fn is_protected(path: &str) -> bool {
    path == "/v1" || path.starts_with("/v1/")
}

/// Middleware: a 401 for a protected request without a valid key, before its body is read.
pub async fn require_key(State(keys): State<ApiKeys>, req: Request, next: Next) -> Response {
    if req.method() == Method::OPTIONS || !is_protected(req.uri().path()) {
        return next.run(req).await;
    }
    let authorization = req
        .headers()
        .get(header::AUTHORIZATION)
        .map(|v| v.as_bytes());
    match keys.check(authorization) {
        Ok(()) => next.run(req).await,
        Err(why) => ApiError::Unauthorized(why).into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_keys_file_skips_comments_blank_lines_and_trims_whitespace_and_cr() {
        let text = "# the keys\r\n\r\n  alpha \r\n#beta\n\tgamma\n";
        assert_eq!(parse_keys(text), vec!["alpha", "gamma"]);
        assert!(ApiKeys::from_text("# only a comment\n\n").is_none());
    }

    #[test]
    fn only_a_bearer_header_with_a_listed_key_passes() {
        let keys = ApiKeys::from_text("alpha\ngamma\n").unwrap();
        assert_eq!(keys.check(Some(b"Bearer alpha")), Ok(()));
        assert_eq!(keys.check(Some(b"bearer gamma")), Ok(()));
        assert_eq!(keys.check(None), Err(Unauthorized::Missing));
        assert_eq!(keys.check(Some(b"Bearer beta")), Err(Unauthorized::Wrong));
        assert_eq!(keys.check(Some(b"Bearer alph")), Err(Unauthorized::Wrong));
        for bad in [
            &b"alpha"[..],
            b"Basic alpha",
            b"Bearer ",
            b"Bearer",
            b"\xff\xfe",
        ] {
            assert_eq!(
                keys.check(Some(bad)),
                Err(Unauthorized::Malformed),
                "{bad:?}"
            );
        }
    }

    #[test]
    fn the_open_routes_need_no_key() {
        for open in [
            "/",
            "/healthz",
            "/readyz",
            "/metrics",
            "/openapi.json",
            "/docs/",
            "/v1x",
        ] {
            assert!(!is_protected(open), "{open}");
        }
        for p in ["/v1/plan", "/v1/plan/batch", "/v1/models", "/v1"] {
            assert!(is_protected(p), "{p}");
        }
    }

    #[test]
    fn a_missing_file_is_an_error_naming_it() {
        let e = ApiKeys::load(Path::new("/nonexistent/keys.txt")).unwrap_err();
        assert!(format!("{e:#}").contains("/nonexistent/keys.txt"), "{e:#}");
    }
}
