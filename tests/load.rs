//! The service under load and abuse (docs/model.md §11.6), on loopback only: admission
//! by cost, cancellation of abandoned work, slow and idle clients, and a
//! flood of optimiser batches beside policy plans.
//!
//! These tests read process-wide figures (the planned-query counter, CPU
//! time), so they run one at a time (`serial`). The flood is short here
//! (`FLOOD_SECONDS`, default 4; batches of 32 optimiser queries against
//! limits of 64 and 32) with CI bounds (250 ms: the CI machine is shared
//! and the test binary is not optimised); `make flood` runs it for 20 s on the
//! release build with the default limits, batches of 256 and the bounds of
//! docs/model.md §11.6 (`FLOOD_P99_MS=10`, `FLOOD_REFUSAL_MS=10`) and prints its figures.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use common::{FIXTURE_SEED, assert_problem, cli, models_dir, pointers, spawn_app_with};
use serde_json::{Value, json};

/// One test at a time: they share the metrics recorder and the CPU.
async fn serial() -> tokio::sync::MutexGuard<'static, ()> {
    static LOCK: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());
    LOCK.lock().await
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn optimizer_batch(queries: usize) -> Value {
    let q: Vec<Value> = (0..queries)
        .map(|i| {
            json!({"start": {"x": -2.0 + 0.01 * i as f64}, "goal": {"x": 1.0}, "planner": "optimizer",
                   "obstacle": {"x": 0.0, "y": 0.0, "radius": 1.5, "danger": 0.9}})
        })
        .collect();
    json!({"queries": q})
}

fn policy_plan(i: usize) -> Value {
    let x = -4.0 + 8.0 * (i % 17) as f64 / 16.0;
    json!({"start": {"x": x}, "goal": {"x": -x / 2.0},
           "obstacle": {"x": 0.5, "y": 0.0, "radius": 1.0, "danger": 0.7}})
}

/// `pedplan_planned_queries_total{planner="<planner>"}` from `/metrics`.
async fn planned(client: &reqwest::Client, base: &str, planner: &str) -> u64 {
    let text = client
        .get(format!("{base}/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    let prefix = format!("pedplan_planned_queries_total{{planner=\"{planner}\"}} ");
    text.lines()
        .find_map(|l| l.strip_prefix(&prefix))
        .map_or(0, |v| v.trim().parse::<f64>().unwrap() as u64)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn past_capacity_a_batch_is_refused_at_once_with_retry_after() {
    let _serial = serial().await;
    // Capacity: the largest batch of these limits, 64 optimiser queries
    // with the SFM, so a second such batch cannot run beside a first.
    let app = spawn_app_with(|a| {
        a.batch_limit = 64;
        a.batch_optimizer_limit = 64;
    })
    .await;
    // The counter is the process's: earlier tests in this binary count too.
    let baseline = planned(&app.client, &app.address, "optimizer").await;
    let first = {
        let (client, url) = (app.client.clone(), app.url("/v1/plan/batch"));
        tokio::spawn(async move {
            client
                .post(url)
                .json(&optimizer_batch(64))
                .send()
                .await
                .unwrap()
        })
    };
    let before = Instant::now();
    loop {
        if planned(&app.client, &app.address, "optimizer").await > baseline {
            break;
        }
        assert!(
            before.elapsed() < Duration::from_secs(20),
            "the first batch never started"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let sent = Instant::now();
    let r = app.post_json("/v1/plan/batch", &optimizer_batch(64)).await;
    let took = sent.elapsed();
    let retry_after = r
        .headers()
        .get("retry-after")
        .map(|v| v.to_str().unwrap().to_string());
    let p = assert_problem(r, 503).await;
    assert_eq!(p["type"], "/problems/overloaded");
    let retry_after: u64 = retry_after
        .expect("Retry-After")
        .parse()
        .expect("whole seconds");
    assert!(retry_after >= 1);
    assert!(took < Duration::from_millis(500), "refused after {took:?}");
    // A policy plan still fits beside the batch.
    assert_eq!(
        app.post_json("/v1/plan", &policy_plan(1)).await.status(),
        200
    );
    assert_eq!(first.await.unwrap().status(), 200);
    app.stop().await;
}

#[tokio::test]
async fn more_optimiser_queries_than_the_limit_is_a_422_naming_queries_and_the_limit() {
    let _serial = serial().await;
    let app = spawn_app_with(|a| a.batch_optimizer_limit = 3).await;
    let p = assert_problem(
        app.post_json("/v1/plan/batch", &optimizer_batch(4)).await,
        422,
    )
    .await;
    assert_eq!(pointers(&p), ["/queries"]);
    assert!(p["detail"].as_str().unwrap().contains("at most 3"), "{p}");
    let r = app.post_json("/v1/plan/batch", &optimizer_batch(3)).await;
    assert_eq!(r.status(), 200);
    app.stop().await;
}

#[tokio::test]
async fn a_batch_over_the_limit_is_refused_while_it_is_parsed() {
    let _serial = serial().await;
    let app = spawn_app_with(|a| a.batch_limit = 5).await;
    // The sixth query is malformed: a parser that read the whole batch
    // first would name it; one that stops at the limit names /queries.
    let mut q: Vec<Value> = (0..5).map(policy_plan).collect();
    q.push(json!({"start": "nonsense"}));
    let p = assert_problem(
        app.post_json("/v1/plan/batch", &json!({"queries": q}))
            .await,
        422,
    )
    .await;
    assert_eq!(pointers(&p), ["/queries"], "{p}");
    assert!(
        p["errors"][0]["message"]
            .as_str()
            .unwrap()
            .contains("at most 5"),
        "{p}"
    );
    app.stop().await;
}

#[tokio::test]
async fn sfm_trajectory_false_drops_only_the_trajectory() {
    let _serial = serial().await;
    let app = spawn_app_with(|_| {}).await;
    let mut q = policy_plan(3);
    q["sfm"] = json!(true);
    let with: Value = app.post_json("/v1/plan", &q).await.json().await.unwrap();
    q["sfm_trajectory"] = json!(false);
    let without: Value = app.post_json("/v1/plan", &q).await.json().await.unwrap();
    assert!(with["sfm"]["trajectory"].as_array().unwrap().len() > 10);
    assert!(without["sfm"].get("trajectory").is_none(), "{without}");
    for key in ["path", "reward", "metrics", "reached_goal"] {
        assert_eq!(with["sfm"][key], without["sfm"][key], "{key}");
    }
    let batch: Value = app
        .post_json("/v1/plan/batch", &json!({"queries": [q]}))
        .await
        .json()
        .await
        .unwrap();
    assert!(batch["results"][0]["sfm"].get("trajectory").is_none());
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_timed_out_batch_stops_planning_within_100_ms_of_its_503() {
    let _serial = serial().await;
    // A timeout that lets a few of the batch's queries finish on this
    // machine (300 ms, or ten queries' time where one takes longer), so that
    // the batch has started and not finished at its 503.
    let one = {
        use pedplan::optimizer::{OptimizerConfig, optimize};
        let scene = pedplan::scene::Scene::new(
            -2.0,
            1.0,
            &[pedplan::scene::Obstacle::new(0.0, 0.0, 1.5, 0.9).unwrap()],
        )
        .unwrap();
        let p = pedplan::personality::Preset::Default.personality();
        let t = Instant::now();
        optimize(&scene, &p, &[], &OptimizerConfig::default());
        t.elapsed()
    };
    let timeout = Duration::from_millis(300).max(10 * one);
    let app = spawn_app_with(|a| a.request_timeout = timeout).await;
    let start = planned(&app.client, &app.address, "optimizer").await;
    let p = assert_problem(
        app.post_json("/v1/plan/batch", &optimizer_batch(256)).await,
        503,
    )
    .await;
    assert_eq!(p["type"], "/problems/timeout");
    let answered = Instant::now();
    let at_503 = planned(&app.client, &app.address, "optimizer").await;
    assert!(
        at_503 > start,
        "the batch had started planning (timeout {timeout:?}, one query {one:?})"
    );
    assert!(at_503 - start < 256, "the batch had not finished");
    let wait = Duration::from_millis(100).saturating_sub(answered.elapsed());
    tokio::time::sleep(wait).await;
    let settled = planned(&app.client, &app.address, "optimizer").await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let later = planned(&app.client, &app.address, "optimizer").await;
    assert_eq!(
        later, settled,
        "planning went on more than 100 ms after the 503 ({start} at the start, {at_503} at the 503, {settled} 100 ms after, {later} 600 ms after)"
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_goes_away_stops_its_batch() {
    let _serial = serial().await;
    let app = spawn_app_with(|_| {}).await;
    let client = reqwest::Client::builder()
        .timeout(Duration::from_millis(300))
        .build()
        .unwrap();
    let start = planned(&app.client, &app.address, "optimizer").await;
    let r = client
        .post(app.url("/v1/plan/batch"))
        .json(&optimizer_batch(256))
        .send()
        .await;
    assert!(r.is_err(), "the client gave up");
    tokio::time::sleep(Duration::from_millis(200)).await;
    let settled = planned(&app.client, &app.address, "optimizer").await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let later = planned(&app.client, &app.address, "optimizer").await;
    assert!(settled - start < 256, "the batch had not finished");
    assert_eq!(later, settled, "planning went on after the client left");
    app.stop().await;
}

/// Opens `n` connections that each send half a request head and then nothing.
fn half_sent(addr: &str, n: usize) -> Vec<TcpStream> {
    (0..n)
        .map(|_| {
            let mut s = TcpStream::connect(addr).expect("connect");
            s.write_all(b"POST /v1/plan HTTP/1.1\r\nHost: pedplan\r\nContent-Ty")
                .unwrap();
            s
        })
        .collect()
}

/// Whether the server has closed `s` (EOF or reset) within `limit`.
fn closed_within(s: &mut TcpStream, limit: Duration) -> bool {
    s.set_read_timeout(Some(limit)).unwrap();
    let mut buf = [0u8; 512];
    loop {
        match s.read(&mut buf) {
            Ok(0) => return true,
            Ok(_) => continue, // a 408 or similar before the close
            Err(e)
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::TimedOut =>
            {
                return false;
            }
            Err(_) => return true,
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn half_sent_requests_are_closed_after_the_header_timeout_and_healthz_stays_fast() {
    let _serial = serial().await;
    let app = spawn_app_with(|a| a.header_timeout = Duration::from_secs(5)).await;
    let addr = app.address.trim_start_matches("http://").to_string();
    let opened = Instant::now();
    // Eight threads of 50 each, so that opening them takes well under the timeout.
    let mut openers = Vec::new();
    for _ in 0..8 {
        let addr = addr.clone();
        openers.push(tokio::task::spawn_blocking(move || half_sent(&addr, 50)));
    }
    let mut slow = Vec::new();
    for o in openers {
        slow.extend(o.await.unwrap());
    }
    let all_open = opened.elapsed();
    // While they hang, a fresh connection is answered at once.
    let mut worst = Duration::ZERO;
    for _ in 0..20 {
        let fresh = reqwest::Client::builder()
            .pool_max_idle_per_host(0)
            .build()
            .unwrap();
        let t = Instant::now();
        assert_eq!(
            fresh
                .get(app.url("/healthz"))
                .send()
                .await
                .unwrap()
                .status(),
            200
        );
        worst = worst.max(t.elapsed());
    }
    let checked = opened.elapsed();
    println!(
        "400 half-sent requests open after {all_open:?}; 20 /healthz on fresh connections by {checked:?}, the slowest {worst:?}"
    );
    assert!(
        checked < Duration::from_secs(3),
        "the checks ran while the slow connections were open"
    );
    assert!(
        worst < Duration::from_millis(100),
        "/healthz took {worst:?} beside 400 slow connections"
    );
    // Every slow connection is closed soon after the header timeout.
    let closed = tokio::task::spawn_blocking(move || {
        let deadline = opened + Duration::from_secs(9);
        slow.iter_mut()
            .map(|s| {
                let left = deadline.saturating_duration_since(Instant::now());
                closed_within(s, left.max(Duration::from_millis(1)))
            })
            .filter(|&closed| closed)
            .count()
    })
    .await
    .unwrap();
    println!(
        "all closed {:?} after the first was opened",
        opened.elapsed()
    );
    assert_eq!(
        closed, 400,
        "connections closed within 9 s of opening (header timeout 5 s)"
    );
    assert!(
        opened.elapsed() >= Duration::from_millis(4900),
        "not closed before the timeout"
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idle_keep_alive_connection_is_closed_after_the_idle_timeout() {
    let _serial = serial().await;
    let app = spawn_app_with(|a| a.idle_timeout = Duration::from_millis(300)).await;
    let addr = app.address.trim_start_matches("http://").to_string();
    let mut s = TcpStream::connect(&addr).unwrap();
    s.write_all(b"GET /healthz HTTP/1.1\r\nHost: pedplan\r\n\r\n")
        .unwrap();
    let mut buf = [0u8; 1024];
    let n = s.read(&mut buf).unwrap();
    assert!(String::from_utf8_lossy(&buf[..n]).starts_with("HTTP/1.1 200"));
    let t = Instant::now();
    assert!(
        closed_within(&mut s, Duration::from_secs(3)),
        "still open after 3 s"
    );
    assert!(
        t.elapsed() >= Duration::from_millis(250),
        "closed before the idle timeout"
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_connection_beyond_the_cap_gets_a_503_and_is_closed() {
    let _serial = serial().await;
    let app = spawn_app_with(|a| a.max_connections = 3).await;
    let addr = app.address.trim_start_matches("http://").to_string();
    let _held = half_sent(&addr, 3);
    tokio::time::sleep(Duration::from_millis(100)).await;
    let mut extra = TcpStream::connect(&addr).unwrap();
    extra
        .set_read_timeout(Some(Duration::from_secs(3)))
        .unwrap();
    let mut reply = String::new();
    let _ = extra.read_to_string(&mut reply);
    assert!(reply.starts_with("HTTP/1.1 503"), "{reply:?}");
    assert!(reply.contains("/problems/overloaded"), "{reply:?}");
    drop(_held);
    tokio::time::sleep(Duration::from_millis(200)).await;
    assert_eq!(app.get("/healthz").await.status(), 200);
    app.stop().await;
}

// ---------------------------------------------------------------------------
// The flood, against the real binary (its CPU time is its own).

struct Server {
    child: Child,
    base: String,
    _models: tempfile::TempDir,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start_binary(extra: &[&str]) -> Server {
    let models = models_dir(&[("default", FIXTURE_SEED)]);
    let mut child = cli!()
        .args([
            "serve",
            "--addr",
            "127.0.0.1:0",
            "--log-format",
            "json",
            "--models",
        ])
        .arg(models.path())
        .args(extra)
        .command()
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("pedplan serve starts");
    let mut stderr = child.stderr.take().unwrap();
    let mut log = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    let base = loop {
        let mut buf = [0u8; 4096];
        let n = stderr.read(&mut buf).unwrap_or(0);
        assert!(
            n > 0 && Instant::now() < deadline,
            "the server did not start: {}",
            String::from_utf8_lossy(&log)
        );
        log.extend_from_slice(&buf[..n]);
        let text = String::from_utf8_lossy(&log);
        if let Some(i) = text.find("\"addr\":\"127.0.0.1:") {
            let rest = &text[i + 8..];
            if let Some(end) = rest.find('"') {
                break format!("http://{}", &rest[..end]);
            }
        }
    };
    // Keep draining the log so the server never blocks on it.
    std::thread::spawn(move || {
        let mut sink = [0u8; 4096];
        while stderr.read(&mut sink).unwrap_or(0) > 0 {}
    });
    Server {
        child,
        base,
        _models: models,
    }
}

/// The CPU time (user + system) of process `pid` so far.
fn cpu_time(pid: u32) -> Duration {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("/proc/<pid>/stat");
    let after_name = &stat[stat.rfind(')').unwrap() + 2..];
    let fields: Vec<&str> = after_name.split_whitespace().collect();
    // Fields 14 and 15 of proc(5), counted from the state field (3).
    let ticks: u64 = fields[11].parse::<u64>().unwrap() + fields[12].parse::<u64>().unwrap();
    // SAFETY: sysconf has no preconditions.
    let per_s = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as u64;
    Duration::from_secs_f64(ticks as f64 / per_s as f64)
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    if sorted.is_empty() {
        return Duration::ZERO;
    }
    sorted[((sorted.len() as f64 * p).ceil() as usize).clamp(1, sorted.len()) - 1]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_flood_of_optimiser_batches_leaves_policy_plans_fast_and_the_server_idle_after() {
    let _serial = serial().await;
    let seconds: f64 = env_or("FLOOD_SECONDS", 4.0);
    let p99_bound = Duration::from_millis(env_or("FLOOD_P99_MS", 250));
    let refusal_bound = Duration::from_millis(env_or("FLOOD_REFUSAL_MS", 250));
    let flooders: usize = env_or("FLOOD_CLIENTS", 4);
    // CI: batches of 32 optimiser queries on a server whose limits (and so
    // capacity) fit one such batch; `make flood`: the default limits and
    // batches of 256.
    let limit: usize = env_or("FLOOD_OPTIMIZER_LIMIT", 32);
    let batch_limit: usize = env_or("FLOOD_BATCH_LIMIT", 64);
    let server = start_binary(&[
        "--batch-optimizer-limit",
        &limit.to_string(),
        "--batch-limit",
        &batch_limit.to_string(),
    ]);
    let pid = server.child.id();
    let base = server.base.clone();
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(60))
        .pool_max_idle_per_host(64)
        .build()
        .unwrap();
    // Warm up (ONNX Runtime sessions, the pools).
    for i in 0..50 {
        client
            .post(format!("{base}/v1/plan"))
            .json(&policy_plan(i))
            .send()
            .await
            .unwrap();
    }
    let until = Instant::now() + Duration::from_secs_f64(seconds);
    let batch = std::sync::Arc::new(serde_json::to_vec(&optimizer_batch(limit)).unwrap());
    let mut floods = Vec::new();
    for _ in 0..flooders {
        let (client, base, batch) = (client.clone(), base.clone(), batch.clone());
        floods.push(tokio::spawn(async move {
            let (mut ok, mut refused, mut refusal_times, mut other) =
                (0, 0, Vec::new(), Vec::new());
            while Instant::now() < until {
                let t = Instant::now();
                let r = client
                    .post(format!("{base}/v1/plan/batch"))
                    .header("content-type", "application/json")
                    .body(batch.as_ref().clone())
                    .send()
                    .await
                    .unwrap();
                let status = r.status().as_u16();
                let body = r.bytes().await.unwrap();
                match status {
                    200 => ok += 1,
                    503 => {
                        refusal_times.push(t.elapsed());
                        refused += 1;
                        let p: Value = serde_json::from_slice(&body).unwrap();
                        assert_eq!(p["type"], "/problems/overloaded", "{p}");
                    }
                    s => other.push(s),
                }
            }
            (ok, refused, refusal_times, other)
        }));
    }
    let mut latencies = Vec::new();
    let mut policy_failures = Vec::new();
    let mut i = 0;
    while Instant::now() < until {
        let t = Instant::now();
        let r = client
            .post(format!("{base}/v1/plan"))
            .json(&policy_plan(i))
            .send()
            .await
            .unwrap();
        let status = r.status().as_u16();
        let _ = r.bytes().await.unwrap();
        latencies.push(t.elapsed());
        if status != 200 {
            policy_failures.push(status);
        }
        i += 1;
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    let (mut ok, mut refused, mut refusal_times, mut other) = (0, 0, Vec::new(), Vec::new());
    for f in floods {
        let (o, r, t, s) = f.await.unwrap();
        ok += o;
        refused += r;
        refusal_times.extend(t);
        other.extend(s);
    }
    let last_answer = Instant::now();
    tokio::time::sleep(Duration::from_secs(1).saturating_sub(last_answer.elapsed())).await;
    let cpu_before = cpu_time(pid);
    tokio::time::sleep(Duration::from_millis(500)).await;
    let idle_cpu = cpu_time(pid) - cpu_before;

    latencies.sort();
    refusal_times.sort();
    let (p50, p99) = (percentile(&latencies, 0.5), percentile(&latencies, 0.99));
    let refusal_p99 = percentile(&refusal_times, 0.99);
    println!(
        "flood: {seconds} s, {flooders} clients sending batches of {limit} optimiser queries: {ok} answered, {refused} refused (p99 {refusal_p99:?}, max {:?}); {} policy plans beside: p50 {p50:?}, p99 {p99:?}, max {:?}; server CPU from 1 s after the last answer: {idle_cpu:?} in 0.5 s",
        refusal_times.last().copied().unwrap_or_default(),
        latencies.len(),
        latencies.last().copied().unwrap_or_default(),
    );
    assert!(
        other.is_empty(),
        "statuses other than 200 and 503: {other:?}"
    );
    assert!(
        policy_failures.is_empty(),
        "policy plans failed: {policy_failures:?}"
    );
    assert!(ok >= 1, "no batch was answered");
    assert!(refused >= 1, "the flood never reached capacity");
    assert!(
        refusal_p99 <= refusal_bound,
        "refusals took {refusal_p99:?} (p99)"
    );
    assert!(
        p99 <= p99_bound,
        "policy plans' p99 was {p99:?} during the flood"
    );
    assert!(
        idle_cpu < Duration::from_millis(50),
        "the server still burnt {idle_cpu:?} of CPU in 0.5 s after the flood"
    );
}

/// The resident memory of process `pid`, bytes.
fn rss_bytes(pid: u32) -> u64 {
    let status =
        std::fs::read_to_string(format!("/proc/{pid}/status")).expect("/proc/<pid>/status");
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .expect("VmRSS")
        * 1024
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_batch_of_10000_plans_with_the_sfm_raises_the_servers_memory_by_at_most_128_mib() {
    let _serial = serial().await;
    let server = start_binary(&[]);
    let pid = server.child.id();
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(600))
        .build()
        .unwrap();
    let queries: Vec<Value> = (0..10_000)
        .map(|i| {
            let mut q = policy_plan(i);
            q["sfm"] = json!(true);
            q
        })
        .collect();
    let body = serde_json::to_vec(&json!({"queries": queries})).unwrap();
    // Warm up: the pools, ONNX Runtime, the allocator's arenas.
    let small = serde_json::to_vec(&json!({"queries": &queries[..300]})).unwrap();
    for _ in 0..2 {
        let r = client
            .post(format!("{}/v1/plan/batch", server.base))
            .header("content-type", "application/json")
            .body(small.clone())
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200);
        let _ = r.bytes().await.unwrap();
    }
    let before = rss_bytes(pid);
    let peak = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(before));
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let sampler = {
        let (peak, done) = (peak.clone(), done.clone());
        std::thread::spawn(move || {
            while !done.load(std::sync::atomic::Ordering::Relaxed) {
                peak.fetch_max(rss_bytes(pid), std::sync::atomic::Ordering::Relaxed);
                std::thread::sleep(Duration::from_millis(10));
            }
        })
    };
    let mut r = client
        .post(format!("{}/v1/plan/batch", server.base))
        .header("content-type", "application/json")
        .body(body)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let (mut bytes, mut head, mut tail) = (0usize, Vec::new(), Vec::new());
    while let Some(chunk) = r.chunk().await.unwrap() {
        if head.len() < 16 {
            head.extend_from_slice(&chunk[..chunk.len().min(16)]);
        }
        tail = chunk[chunk.len().saturating_sub(2)..].to_vec();
        bytes += chunk.len();
    }
    done.store(true, std::sync::atomic::Ordering::Relaxed);
    sampler.join().unwrap();
    let rise = peak
        .load(std::sync::atomic::Ordering::Relaxed)
        .saturating_sub(before);
    println!(
        "10 000 plans with the SFM: {:.0} MB of JSON; server RSS {:.0} MiB before, peak {:.0} MiB (+{:.0} MiB), {:.0} MiB after",
        bytes as f64 / 1e6,
        before as f64 / 1048576.0,
        (before + rise) as f64 / 1048576.0,
        rise as f64 / 1048576.0,
        rss_bytes(pid) as f64 / 1048576.0
    );
    assert!(
        head.starts_with(br#"{"results":[{"#),
        "{:?}",
        String::from_utf8_lossy(&head)
    );
    assert_eq!(tail, b"]}", "the answer is complete");
    assert!(
        bytes > 100_000_000,
        "{bytes} bytes: the trajectories are there"
    );
    assert!(rise <= 128 << 20, "RSS rose by {} MiB", rise >> 20);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_stops_reading_a_streamed_answer_gives_up_its_work() {
    let _serial = serial().await;
    let app = spawn_app_with(|a| a.request_timeout = Duration::from_secs(2)).await;
    let queries: Vec<Value> = (0..10_000)
        .map(|i| {
            let mut q = policy_plan(i);
            q["sfm"] = json!(true);
            q
        })
        .collect();
    let body = serde_json::to_vec(&json!({"queries": queries})).unwrap();
    let start = planned(&app.client, &app.address, "policy").await;
    let addr = app.address.trim_start_matches("http://").to_string();
    // Send the request, read the first bytes of the answer, then nothing.
    let mut stalled = tokio::task::spawn_blocking(move || {
        let mut s = TcpStream::connect(&addr).unwrap();
        write!(
            s,
            "POST /v1/plan/batch HTTP/1.1\r\nHost: pedplan\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
            body.len()
        )
        .unwrap();
        s.write_all(&body).unwrap();
        let mut head = [0u8; 64];
        s.read_exact(&mut head).unwrap();
        assert!(head.starts_with(b"HTTP/1.1 200"), "{:?}", String::from_utf8_lossy(&head));
        s
    })
    .await
    .unwrap();
    tokio::time::sleep(Duration::from_secs(4)).await;
    let settled = planned(&app.client, &app.address, "policy").await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let later = planned(&app.client, &app.address, "policy").await;
    assert_eq!(
        later, settled,
        "planning went on for a client that stopped reading"
    );
    assert!(
        settled - start < 10_000,
        "the whole batch was planned ({})",
        settled - start
    );
    // The server ended the answer (cut it short).
    stalled
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let mut rest = Vec::new();
    let _ = stalled.read_to_end(&mut rest);
    assert!(!rest.ends_with(b"]}"), "the answer was not completed");
    app.stop().await;
}
