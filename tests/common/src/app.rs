//! The real server on `127.0.0.1:0` and a reqwest client for it: production
//! and tests start it the same way (`Application::build`), on random-weights
//! fixture models loaded through ONNX Runtime.

use std::time::Duration;

use pedplan::policy::testing::write_random_model;
use pedplan::server::Application;
use pedplan::server::config::ServeArgs;
use serde_json::Value;
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

/// A running server and a client for it.
pub struct TestApp {
    /// `http://127.0.0.1:<port>`.
    pub address: String,
    /// A client with a 120 s timeout.
    pub client: reqwest::Client,
    shutdown: Option<oneshot::Sender<()>>,
    server: Option<JoinHandle<std::io::Result<()>>>,
    _models: tempfile::TempDir,
}

/// Seed of the fixture model `default` (random weights: a real ONNX model
/// with the real observation layout that plans poorly).
pub const FIXTURE_SEED: u64 = 7;

/// A server on a models folder holding one random-weights fixture model,
/// `default`, loaded through ONNX Runtime as in production.
pub async fn spawn_app() -> TestApp {
    spawn_app_with(|_| {}).await
}

/// As [`spawn_app`], with the settings adjusted by `configure`.
pub async fn spawn_app_with(configure: impl FnOnce(&mut ServeArgs)) -> TestApp {
    let models = models_dir(&[("default", FIXTURE_SEED)]);
    let mut args = ServeArgs::for_tests(models.path());
    configure(&mut args);
    let app = Application::build(&args).await.expect("the server starts");
    start(app, models)
}

/// A server with an empty models folder (not ready; the optimizer works).
pub async fn spawn_app_without_models() -> TestApp {
    let models = tempfile::tempdir().expect("temp dir");
    let args = ServeArgs::for_tests(models.path());
    let app = Application::build(&args).await.expect("the server starts");
    start(app, models)
}

/// A server on the models `(id, seed)` given.
pub async fn spawn_app_with_models(models: &[(&str, u64)]) -> TestApp {
    let dir = models_dir(models);
    let args = ServeArgs::for_tests(dir.path());
    let app = Application::build(&args).await.expect("the server starts");
    start(app, dir)
}

/// A temporary models folder with random-weights fixture models.
pub fn models_dir(models: &[(&str, u64)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    for (id, seed) in models {
        write_random_model(dir.path(), id, *seed).expect("the fixture model is written");
    }
    dir
}

/// Builds a server on `args` (to test startup failures).
pub async fn build_app(args: &ServeArgs) -> anyhow::Result<Application> {
    Application::build(args).await
}

fn start(app: Application, models: tempfile::TempDir) -> TestApp {
    let port = app.port();
    let (tx, rx) = oneshot::channel::<()>();
    let server = tokio::spawn(app.run_until(async {
        let _ = rx.await;
    }));
    TestApp {
        address: format!("http://127.0.0.1:{port}"),
        client: reqwest::Client::builder()
            .timeout(Duration::from_secs(120))
            .build()
            .expect("client"),
        shutdown: Some(tx),
        server: Some(server),
        _models: models,
    }
}

impl TestApp {
    /// The server's models folder (to run the CLI on the same models).
    pub fn models_dir(&self) -> &std::path::Path {
        self._models.path()
    }

    /// The address of `path` on this server.
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.address)
    }

    /// `GET path`.
    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.client
            .get(self.url(path))
            .send()
            .await
            .expect("request sent")
    }

    /// `POST path` with `body` as JSON.
    pub async fn post_json(&self, path: &str, body: &Value) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .expect("request sent")
    }

    /// Posts `body` as it is, with the given content type (none if `None`).
    pub async fn post_raw(
        &self,
        path: &str,
        body: impl Into<reqwest::Body>,
        content_type: Option<&str>,
    ) -> reqwest::Response {
        let mut req = self.client.post(self.url(path)).body(body);
        if let Some(ct) = content_type {
            req = req.header("content-type", ct);
        }
        req.send().await.expect("request sent")
    }

    /// Asks the server to stop (as SIGTERM would) without waiting.
    pub fn trigger_shutdown(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
    }

    /// Stops the server and waits until it has finished every request.
    pub async fn stop(mut self) {
        self.trigger_shutdown();
        if let Some(server) = self.server.take() {
            server
                .await
                .expect("the server task ends")
                .expect("the server stops cleanly");
        }
    }

    /// Waits for the server task to end after a shutdown was triggered.
    pub async fn wait_stopped(&mut self) {
        if let Some(server) = self.server.take() {
            tokio::time::timeout(Duration::from_secs(60), server)
                .await
                .expect("the server stops within 60 s")
                .expect("the server task ends")
                .expect("the server stops cleanly");
        }
    }
}
