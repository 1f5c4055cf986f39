//! Optional access keys (docs/model.md §11.6): 401 before the body is read, open
//! routes, CORS preflights as without keys, startup errors naming the file.

use std::io::Write;

use serde_json::json;

use common::{assert_problem, build_app, models_dir, spawn_app_with};
use pedplan::server::config::ServeArgs;

fn keys_file(text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::NamedTempFile::new().expect("temp file");
    f.write_all(text.as_bytes()).unwrap();
    f
}

fn plan_body() -> serde_json::Value {
    json!({"start": {"x": -1.0}, "goal": {"x": -2.0}})
}

#[tokio::test]
async fn with_keys_a_v1_request_needs_a_valid_bearer_key() {
    let keys = keys_file("# keys of the test\n\n  s3cret-one \r\ns3cret-two\n");
    let path = keys.path().to_path_buf();
    let app = spawn_app_with(|a| a.api_keys_file = Some(path)).await;
    let send = |auth: Option<&'static str>| {
        let mut r = app.client.post(app.url("/v1/plan")).json(&plan_body());
        if let Some(a) = auth {
            r = r.header("authorization", a);
        }
        r.send()
    };
    for auth in [
        None,
        Some("Bearer wrong"),
        Some("Basic s3cret-one"),
        Some("s3cret-one"),
        Some("Bearer "),
    ] {
        let r = send(auth).await.unwrap();
        let www = r
            .headers()
            .get("www-authenticate")
            .map(|v| v.to_str().unwrap().to_string());
        let p = assert_problem(r, 401).await;
        assert_eq!(p["type"], "/problems/unauthorized", "{auth:?}");
        assert!(
            www.as_deref().unwrap_or("").starts_with("Bearer"),
            "{auth:?}: {www:?}"
        );
        assert!(!p.to_string().contains("s3cret"), "a key leaked into {p}");
    }
    // A header that is not even text is a 401 too, never a 500.
    let r = app
        .client
        .get(app.url("/v1/models"))
        .header(
            "authorization",
            reqwest::header::HeaderValue::from_bytes(b"Bearer \xff\xfe").unwrap(),
        )
        .send()
        .await
        .unwrap();
    assert_problem(r, 401).await;
    for key in ["Bearer s3cret-one", "bearer s3cret-two"] {
        assert_eq!(send(Some(key)).await.unwrap().status(), 200, "{key}");
    }
    for open in ["/healthz", "/readyz", "/metrics", "/openapi.json", "/"] {
        assert_eq!(app.get(open).await.status(), 200, "{open}");
    }
    let metrics = app.get("/metrics").await.text().await.unwrap();
    assert!(!metrics.contains("s3cret"), "a key leaked into /metrics");
    app.stop().await;
}

#[tokio::test]
async fn without_a_key_the_answer_comes_before_the_body_is_read() {
    let keys = keys_file("k1\n");
    let path = keys.path().to_path_buf();
    let app = spawn_app_with(|a| {
        a.api_keys_file = Some(path);
        a.body_limit = 1024;
    })
    .await;
    // Larger than the body limit: a server that read it would say 413.
    let big = vec![b' '; 64 * 1024];
    let r = app
        .post_raw("/v1/plan", big, Some("application/json"))
        .await;
    assert_problem(r, 401).await;
    app.stop().await;
}

#[tokio::test]
async fn cors_preflights_are_answered_as_without_keys() {
    let keys = keys_file("k1\n");
    let path = keys.path().to_path_buf();
    let app = spawn_app_with(|a| {
        a.api_keys_file = Some(path);
        a.cors_origins = vec!["https://viewer.example".into()];
    })
    .await;
    let r = app
        .client
        .request(reqwest::Method::OPTIONS, app.url("/v1/plan"))
        .header("origin", "https://viewer.example")
        .header("access-control-request-method", "POST")
        .header(
            "access-control-request-headers",
            "content-type, authorization",
        )
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(
        r.headers()["access-control-allow-origin"],
        "https://viewer.example"
    );
    let allowed = r.headers()["access-control-allow-headers"]
        .to_str()
        .unwrap()
        .to_ascii_lowercase();
    assert!(allowed.contains("authorization"), "{allowed}");
    app.stop().await;
}

#[tokio::test]
async fn a_keys_file_that_is_missing_or_holds_no_key_stops_startup_naming_it() {
    let models = models_dir(&[]);
    let empty = keys_file("# nothing but a comment\n\n   \n");
    for (path, why) in [
        (empty.path().to_path_buf(), "holds no key"),
        (models.path().join("no-such-keys.txt"), "cannot read"),
    ] {
        let mut args = ServeArgs::for_tests(models.path());
        args.api_keys_file = Some(path.clone());
        let e = build_app(&args).await.err().expect("startup fails");
        let msg = format!("{e:#}");
        assert!(msg.contains(&path.display().to_string()), "{msg}");
        assert!(msg.contains(why), "{msg}");
    }
}
