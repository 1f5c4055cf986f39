//! The built-in path viewer, `GET /`: one self-contained HTML page
//! (`web/index.html`, script and style inline, no CDN) embedded in the binary,
//! so it works offline and behind a path prefix (it fetches relative URLs).
//!
//! The page is served with a strict content security policy: nothing may load
//! but the page itself, which may only call this server's API. Its one inline
//! `<script>` and one inline `<style>` are allowed by their SHA-256 hashes,
//! computed here from the embedded page, so an edit to the page can never
//! leave a stale hash behind (and no `'unsafe-inline'` is needed for scripts).

use std::sync::LazyLock;

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::IntoResponse;
use base64::Engine;
use base64::engine::general_purpose::STANDARD;
use sha2::{Digest, Sha256};

/// The page, as committed in `web/index.html`.
pub const PAGE: &str = include_str!("../../web/index.html");

/// The text between the first `<{tag}>` and the next `</{tag}>`: the page's
/// one inline element of that kind.
fn inline_element<'a>(page: &'a str, tag: &str) -> Option<&'a str> {
    let open = format!("<{tag}>");
    let close = format!("</{tag}>");
    let start = page.find(&open)? + open.len();
    let len = page[start..].find(&close)?;
    Some(&page[start..start + len])
}

/// A CSP hash source (`'sha256-…'`) for an inline element's exact text.
fn hash_source(text: &str) -> String {
    format!(
        "'sha256-{}'",
        STANDARD.encode(Sha256::digest(text.as_bytes()))
    )
}

/// The `content-security-policy` of the page: its own inline script and style
/// (by hash), `fetch` to this origin only, and nothing else: no frames, no
/// forms, no plugins, no other origin.
pub fn content_security_policy(page: &str) -> String {
    let script = inline_element(page, "script").map_or("'none'".to_string(), hash_source);
    let style = inline_element(page, "style").map_or("'none'".to_string(), hash_source);
    format!(
        "default-src 'none'; script-src {script}; style-src {style}; connect-src 'self'; \
         img-src 'self' data:; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
    )
}

static CSP: LazyLock<HeaderValue> = LazyLock::new(|| {
    HeaderValue::from_str(&content_security_policy(PAGE)).expect("the CSP is ASCII")
});

/// The path viewer page.
///
/// Draws the corridor to scale with its obstacles and the paths of the policy,
/// the optimiser and the SFM for a scene the user drags about, each with its
/// reward breakdown; people would rather look at a path than read twelve
/// coordinates.
#[utoipa::path(
    get,
    path = "/",
    operation_id = "viewer",
    tag = "viewer",
    responses((status = 200, description = "The path viewer, a self-contained HTML page (no external assets) that calls `v1/plan` and `v1/personalities`", body = String, content_type = "text/html"))
)]
pub async fn page() -> impl IntoResponse {
    (
        StatusCode::OK,
        [
            (
                header::CONTENT_TYPE,
                HeaderValue::from_static("text/html; charset=utf-8"),
            ),
            (header::CONTENT_SECURITY_POLICY, CSP.clone()),
            (
                header::X_CONTENT_TYPE_OPTIONS,
                HeaderValue::from_static("nosniff"),
            ),
            (
                header::REFERRER_POLICY,
                HeaderValue::from_static("no-referrer"),
            ),
            (header::CACHE_CONTROL, HeaderValue::from_static("no-cache")),
        ],
        PAGE,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_has_exactly_one_inline_script_and_one_inline_style_and_loads_nothing_else() {
        assert_eq!(PAGE.matches("<script").count(), 1);
        assert_eq!(PAGE.matches("<style").count(), 1);
        assert!(
            !PAGE.contains("src=\"http"),
            "no external scripts or images"
        );
        assert!(!PAGE.contains("href=\"http"), "no external style sheets");
        assert!(
            !PAGE.contains("style=\""),
            "style attributes would need 'unsafe-inline'"
        );
    }

    #[test]
    fn the_policy_allows_the_inline_script_by_the_hash_of_its_exact_text() {
        let page = "<html><style>a{}</style><script>alert(1)</script></html>";
        let csp = content_security_policy(page);
        let expected = format!("'sha256-{}'", STANDARD.encode(Sha256::digest(b"alert(1)")));
        assert!(csp.contains(&format!("script-src {expected};")), "{csp}");
        assert!(!csp.contains("unsafe-inline"));
        assert!(csp.contains("connect-src 'self'"));
    }

    #[test]
    fn a_page_without_inline_script_gets_script_src_none() {
        let csp = content_security_policy("<html></html>");
        assert!(csp.contains("script-src 'none';"));
    }
}
