//! `GET /`: the built-in path viewer page (its behaviour in a browser is
//! tested by `make browser-test`, tests/browser/viewer.test.mjs).

use common::spawn_app;

#[tokio::test]
async fn the_viewer_is_served_at_the_root_as_html_with_a_hash_based_content_security_policy() {
    let app = spawn_app().await;
    let response = app.get("/").await;
    assert_eq!(response.status(), 200);
    let header = |name: &str| {
        response
            .headers()
            .get(name)
            .unwrap_or_else(|| panic!("{name} header"))
            .to_str()
            .unwrap()
            .to_string()
    };
    assert_eq!(header("content-type"), "text/html; charset=utf-8");
    assert_eq!(header("x-content-type-options"), "nosniff");
    let csp = header("content-security-policy");
    let body = response.text().await.unwrap();
    assert_eq!(body, pedplan::server::viewer::PAGE);
    assert_eq!(
        csp,
        pedplan::server::viewer::content_security_policy(&body),
        "the hashes are those of the page served"
    );
    for directive in [
        "default-src 'none'",
        "connect-src 'self'",
        "frame-ancestors 'none'",
    ] {
        assert!(csp.contains(directive), "{directive} in {csp}");
    }
    assert!(!csp.contains("unsafe-inline") && !csp.contains("unsafe-eval"));
    app.stop().await;
}

#[tokio::test]
async fn the_viewer_calls_the_api_by_relative_urls_so_it_works_behind_a_path_prefix() {
    let app = spawn_app().await;
    let body = app.get("/").await.text().await.unwrap();
    assert!(body.contains(r#"call("v1/plan""#));
    assert!(body.contains(r#"call("v1/personalities")"#));
    assert!(!body.contains(r#""/v1/"#), "no absolute API paths");
    assert!(!body.contains("https://"), "no other origin");
    assert_eq!(
        body.matches("http://").count(),
        body.matches("http://www.w3.org/2000/svg").count(),
        "no other origin (the SVG namespace is a name, not a load)"
    );
    app.stop().await;
}
