//! Load and soak test of `pedplan serve` on loopback (docs/model.md §11: bad input is
//! never a 5xx or a dropped connection).
//!
//! Starts the server binary on `127.0.0.1:0`, sends mixed traffic at a fixed
//! concurrency for `--seconds` (valid plans of every planner with and without
//! the SFM, batches, evaluates, and ~10 % malformed or out-of-range requests),
//! samples the server's resident memory (`VmRSS` of `/proc/<pid>/status`)
//! every second, then sends SIGTERM while the load goes on. It fails (exit 1)
//! unless: no 5xx; no dropped connection; every good request 200 and every bad
//! one 4xx; the mean RSS of the last sixth of the run within 10 % of the mean
//! of the fourth sixth (after a warm-up of a third); after SIGTERM every request the server
//! read is answered (connections refused by the closed listener, and idle
//! keep-alive connections closed as a request starts on them, were not
//! accepted and are counted apart) and the server exits 0.
//!
//! ```text
//! cargo build --example soak
//! target/debug/examples/soak --server target/release/pedplan --models models --seconds 60 --concurrency 16
//! ```

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use clap::Parser;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};

#[derive(Debug, Parser)]
struct Args {
    /// The `pedplan` binary to serve with.
    #[arg(long)]
    server: PathBuf,
    /// Models folder for `pedplan serve --models`.
    #[arg(long)]
    models: PathBuf,
    /// Seconds of load before the SIGTERM.
    #[arg(long, default_value_t = 60)]
    seconds: u64,
    /// Requests in flight at once.
    #[arg(long, default_value_t = 16)]
    concurrency: usize,
    /// Seed of the traffic mix.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// The kinds of request sent, in the order of [`Kind::ALL`]'s counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Policy,
    PolicySfm,
    Optimizer,
    OptimizerSfm,
    Batch,
    Evaluate,
    Bad,
}

impl Kind {
    const ALL: [Kind; 7] = [
        Kind::Policy,
        Kind::PolicySfm,
        Kind::Optimizer,
        Kind::OptimizerSfm,
        Kind::Batch,
        Kind::Evaluate,
        Kind::Bad,
    ];
    /// One request in 20 of each good kind's share; 2 in 20 bad (10 %).
    fn pick(i: u64) -> Kind {
        match i % 20 {
            0..=5 => Kind::Policy,
            6..=7 => Kind::PolicySfm,
            8..=9 => Kind::Optimizer,
            10 => Kind::OptimizerSfm,
            11..=13 => Kind::Batch,
            14..=17 => Kind::Evaluate,
            _ => Kind::Bad,
        }
    }
    fn index(self) -> usize {
        Kind::ALL.iter().position(|&k| k == self).unwrap()
    }
}

#[derive(Default)]
struct Counters {
    sent: [AtomicU64; 7],
    ok: [AtomicU64; 7],
    server_errors: AtomicU64,
    wrong_status: AtomicU64,
    dropped: AtomicU64,
    refused_after_sigterm: AtomicU64,
    closed_unread_after_sigterm: AtomicU64,
    lost_after_sigterm: AtomicU64,
    answered_after_sigterm: AtomicU64,
    latency_us_sum: AtomicU64,
}

fn scene(rng: &mut impl Rng) -> Value {
    let start = rng.random_range(-4.0..4.0);
    let goal = rng.random_range(-4.0..4.0);
    let preset = [
        "default",
        "cautious",
        "hurried",
        "keep_right",
        "law_abiding",
    ][rng.random_range(0..5)];
    json!({
        "start": {"x": start},
        "goal": {"x": goal},
        "obstacle": {"x": rng.random_range(-4.0..4.0), "y": rng.random_range(-6.0..4.0),
                     "radius": rng.random_range(0.5..2.0), "danger": rng.random_range(0.0..1.0)},
        "personality": {"preset": preset},
    })
}

/// (route, content type, body) of one request of `kind`.
fn request(kind: Kind, rng: &mut impl Rng) -> (&'static str, &'static str, Vec<u8>) {
    let plan = |rng: &mut ChaCha8Rng, planner: &str, sfm: bool| {
        let mut q = scene(rng);
        q["planner"] = json!(planner);
        q["sfm"] = json!(sfm);
        q
    };
    let mut r = ChaCha8Rng::seed_from_u64(rng.random());
    let json_body = |v: Value| serde_json::to_vec(&v).unwrap();
    match kind {
        Kind::Policy => (
            "/v1/plan",
            "application/json",
            json_body(plan(&mut r, "policy", false)),
        ),
        Kind::PolicySfm => (
            "/v1/plan",
            "application/json",
            json_body(plan(&mut r, "policy", true)),
        ),
        Kind::Optimizer => (
            "/v1/plan",
            "application/json",
            json_body(plan(&mut r, "optimizer", false)),
        ),
        Kind::OptimizerSfm => (
            "/v1/plan",
            "application/json",
            json_body(plan(&mut r, "optimizer", true)),
        ),
        Kind::Batch => {
            let mut queries: Vec<Value> = (0..32).map(|_| plan(&mut r, "policy", false)).collect();
            queries.push(plan(&mut r, "optimizer", false));
            (
                "/v1/plan/batch",
                "application/json",
                json_body(json!({"queries": queries})),
            )
        }
        Kind::Evaluate => {
            let mut q = scene(&mut r);
            let (s, g) = (
                q["start"]["x"].as_f64().unwrap(),
                q["goal"]["x"].as_f64().unwrap(),
            );
            let path: Vec<Value> = (0..12)
                .map(|k| {
                    let x = if k == 0 {
                        s
                    } else if k == 11 {
                        g
                    } else {
                        s + (g - s) * k as f64 / 11.0 + r.random_range(-0.5..0.5)
                    };
                    json!({"x": x.clamp(-5.0, 5.0), "y": -12.0 + 2.0 * k as f64})
                })
                .collect();
            q["path"] = json!(path);
            ("/v1/evaluate", "application/json", json_body(q))
        }
        Kind::Bad => match r.random_range(0..8) {
            0 => (
                "/v1/plan",
                "application/json",
                b"{\"start\": {\"x\": ".to_vec(),
            ),
            1 => (
                "/v1/plan",
                "application/json",
                json_body(
                    json!({"start": {"x": 0}, "goal": {"x": 0}, "obstacle": {"x": 0, "y": 0, "radius": 9, "danger": 0.5}}),
                ),
            ),
            2 => (
                "/v1/plan",
                "application/json",
                json_body(
                    json!({"start": {"x": 0}, "goal": {"x": 0}, "personality": {"preset": "brave"}}),
                ),
            ),
            3 => (
                "/v1/plan",
                "text/plain",
                json_body(json!({"start": {"x": 0}, "goal": {"x": 0}})),
            ),
            4 => (
                "/v1/plan",
                "application/json",
                b"{\"start\": {\"x\": NaN}, \"goal\": {\"x\": 0}}".to_vec(),
            ),
            5 => (
                "/v1/plan/batch",
                "application/json",
                json_body(json!({"queries": []})),
            ),
            6 => (
                "/v1/evaluate",
                "application/json",
                json_body(
                    json!({"start": {"x": 0}, "goal": {"x": 0}, "path": [{"x": 0, "y": -12}]}),
                ),
            ),
            _ => (
                "/v1/plan/batch",
                "application/json",
                json_body(
                    json!({"queries": [{"start": {"x": 0}, "goal": {"x": 0}}, {"start": {"x": 17}, "goal": {"x": 0}}]}),
                ),
            ),
        },
    }
}

fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Kills the server if the soak ends early (a failed assertion, a panic).
struct ServerGuard(Child);

impl Drop for ServerGuard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn start_server(args: &Args) -> (ServerGuard, String) {
    let mut child = Command::new(&args.server)
        .args([
            "serve",
            "--addr",
            "127.0.0.1:0",
            "--log-format",
            "json",
            "--models",
        ])
        .arg(&args.models)
        .env("RUST_LOG", "warn,pedplan::server=info")
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .expect("the server binary starts");
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let tx = Some(tx);
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(tx) = tx.as_ref()
                && let Ok(v) = serde_json::from_str::<Value>(&line)
                && v["message"] == "listening"
            {
                let _ = tx.send(v["addr"].as_str().unwrap_or_default().to_string());
            }
            if line.contains("ERROR") || line.contains("panicked") {
                eprintln!("server: {line}");
            }
        }
    });
    let addr = rx
        .recv_timeout(Duration::from_secs(30))
        .expect("the server says where it listens");
    (ServerGuard(child), format!("http://{addr}"))
}

#[tokio::main]
async fn main() {
    let args = Args::parse();
    let (mut server, base) = start_server(&args);
    let pid = server.0.id();
    println!(
        "soak: server pid {pid} at {base}, {} s at concurrency {}",
        args.seconds, args.concurrency
    );
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(60))
        .pool_max_idle_per_host(args.concurrency)
        .build()
        .unwrap();
    let counters = Arc::new(Counters::default());
    let sigterm_sent = Arc::new(AtomicBool::new(false));
    let next = Arc::new(AtomicU64::new(0));
    let started = Instant::now();

    let mut workers = Vec::new();
    for w in 0..args.concurrency {
        let (client, base, counters, sigterm_sent, next) = (
            client.clone(),
            base.clone(),
            counters.clone(),
            sigterm_sent.clone(),
            next.clone(),
        );
        let mut rng = ChaCha8Rng::seed_from_u64(args.seed.wrapping_mul(1000) + w as u64);
        let hard_stop = Duration::from_secs(args.seconds + 60);
        workers.push(tokio::spawn(async move {
            while started.elapsed() < hard_stop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let kind = Kind::pick(i);
                let (path, content_type, body) = request(kind, &mut rng);
                let after_sigterm = sigterm_sent.load(Ordering::SeqCst);
                counters.sent[kind.index()].fetch_add(1, Ordering::Relaxed);
                let t0 = Instant::now();
                let result = client
                    .post(format!("{base}{path}"))
                    .header("content-type", content_type)
                    .body(body)
                    .send()
                    .await;
                let outcome = match result {
                    Ok(r) => {
                        let status = r.status();
                        match r.bytes().await {
                            Ok(_) => Ok(status),
                            Err(e) => Err(format!("{e:?}")),
                        }
                    }
                    Err(e) if sigterm_sent.load(Ordering::SeqCst) && e.is_connect() => {
                        // Not accepted: the listener is closed.
                        counters
                            .refused_after_sigterm
                            .fetch_add(1, Ordering::Relaxed);
                        break;
                    }
                    // The HTTP/1.1 keep-alive race: on SIGTERM the server closes
                    // (FIN or RST) the connections that are idle, i.e. where it
                    // has not read a request; a request the client starts on
                    // one at that moment was never read (hyper finishes every
                    // request it has read), so it was not accepted. A client
                    // cannot tell this apart from a request dropped after it
                    // was read; see docs/benchmarks.md "Soak".
                    Err(e)
                        if sigterm_sent.load(Ordering::SeqCst)
                            && e.is_request()
                            && ["ConnectionReset", "IncompleteMessage"]
                                .iter()
                                .any(|k| format!("{e:?}").contains(k)) =>
                    {
                        counters
                            .closed_unread_after_sigterm
                            .fetch_add(1, Ordering::Relaxed);
                        break;
                    }
                    Err(e) => Err(format!("{e:?}")),
                };
                let status = match outcome {
                    Ok(status) => status,
                    Err(why) => {
                        if after_sigterm || sigterm_sent.load(Ordering::SeqCst) {
                            counters.lost_after_sigterm.fetch_add(1, Ordering::Relaxed);
                            eprintln!("soak: request lost during shutdown: {why}");
                            break;
                        }
                        counters.dropped.fetch_add(1, Ordering::Relaxed);
                        eprintln!("soak: dropped connection on {path}: {why}");
                        continue;
                    }
                };
                if sigterm_sent.load(Ordering::SeqCst) {
                    counters
                        .answered_after_sigterm
                        .fetch_add(1, Ordering::Relaxed);
                }
                counters
                    .latency_us_sum
                    .fetch_add(t0.elapsed().as_micros() as u64, Ordering::Relaxed);
                let good = if kind == Kind::Bad {
                    status.is_client_error()
                } else {
                    status.is_success()
                };
                if status.is_server_error() {
                    counters.server_errors.fetch_add(1, Ordering::Relaxed);
                    eprintln!("soak: {status} on {path} ({kind:?})");
                } else if !good {
                    counters.wrong_status.fetch_add(1, Ordering::Relaxed);
                    eprintln!("soak: unexpected {status} on {path} ({kind:?})");
                } else {
                    counters.ok[kind.index()].fetch_add(1, Ordering::Relaxed);
                }
            }
        }));
    }

    // Resident memory once a second during the load.
    let mut rss: Vec<(f64, u64)> = Vec::new();
    let load_end = Duration::from_secs(args.seconds);
    while started.elapsed() < load_end {
        tokio::time::sleep(Duration::from_secs(1)).await;
        if let Some(kib) = rss_kib(pid) {
            rss.push((started.elapsed().as_secs_f64(), kib));
        }
    }
    let sent_before_sigterm: u64 = counters
        .sent
        .iter()
        .map(|c| c.load(Ordering::Relaxed))
        .sum();

    // SIGTERM under load: the workers keep sending until the listener is gone.
    sigterm_sent.store(true, Ordering::SeqCst);
    let status = Command::new("kill")
        .args(["-TERM", &pid.to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success(), "kill -TERM {pid} failed");
    let sigterm_at = Instant::now();
    let exit = loop {
        if let Some(exit) = server.0.try_wait().expect("waiting for the server") {
            break Some(exit);
        }
        if sigterm_at.elapsed() > Duration::from_secs(40) {
            break None;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let shutdown_s = sigterm_at.elapsed().as_secs_f64();
    for w in workers {
        let _ = tokio::time::timeout(Duration::from_secs(70), w).await;
    }
    let elapsed = started.elapsed().as_secs_f64();

    // Report.
    let c = &counters;
    let total_sent: u64 = c.sent.iter().map(|x| x.load(Ordering::Relaxed)).sum();
    let total_ok: u64 = c.ok.iter().map(|x| x.load(Ordering::Relaxed)).sum();
    println!(
        "soak: {total_sent} requests in {elapsed:.1} s ({:.0} req/s during the load), mean latency {:.1} ms",
        sent_before_sigterm as f64 / args.seconds as f64,
        c.latency_us_sum.load(Ordering::Relaxed) as f64 / total_ok.max(1) as f64 / 1e3
    );
    for k in Kind::ALL {
        println!(
            "  {:<13} sent {:>7}  as expected {:>7}",
            format!("{k:?}"),
            c.sent[k.index()].load(Ordering::Relaxed),
            c.ok[k.index()].load(Ordering::Relaxed)
        );
    }
    let mean = |lo: f64, hi: f64| {
        let v: Vec<f64> = rss
            .iter()
            .filter(|(t, _)| *t >= lo && *t < hi)
            .map(|(_, k)| *k as f64)
            .collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    let d = args.seconds as f64;
    // Warm-up is the first third (the blocking pool and the allocator's
    // arenas fill up); the baseline is the next sixth.
    let baseline = mean(d / 3.0, d / 2.0);
    let last = mean(d - d / 6.0, d + 1.0);
    let peak = rss.iter().map(|(_, k)| *k).max().unwrap_or(0);
    let five_xx = c.server_errors.load(Ordering::Relaxed);
    let wrong = c.wrong_status.load(Ordering::Relaxed);
    let dropped = c.dropped.load(Ordering::Relaxed);
    let lost = c.lost_after_sigterm.load(Ordering::Relaxed);
    println!("soak: 5xx {five_xx}, unexpected status {wrong}, dropped connections {dropped}");
    let mut failures = Vec::new();
    match (baseline, last) {
        (Some(b), Some(l)) => {
            let change = (l - b) / b;
            println!(
                "soak: VmRSS mean {:.1} MiB over {:.0}-{:.0} s, {:.1} MiB over the last {:.0} s ({:+.1} %), peak {:.1} MiB",
                b / 1024.0,
                d / 3.0,
                d / 2.0,
                l / 1024.0,
                d / 6.0,
                change * 100.0,
                peak as f64 / 1024.0
            );
            if change.abs() > 0.10 {
                failures.push(format!(
                    "resident memory changed by {:+.1} % (limit ±10 %)",
                    change * 100.0
                ));
            }
        }
        _ => failures.push("too few VmRSS samples (run at least 6 s)".to_string()),
    }
    println!(
        "soak: after SIGTERM: {} answered, {} refused (listener closed), {} closed unread (idle keep-alive closed), {lost} lost; server exited {exit:?} {shutdown_s:.2} s after SIGTERM",
        c.answered_after_sigterm.load(Ordering::Relaxed),
        c.refused_after_sigterm.load(Ordering::Relaxed),
        c.closed_unread_after_sigterm.load(Ordering::Relaxed)
    );
    if five_xx > 0 {
        failures.push(format!("{five_xx} responses were 5xx"));
    }
    if wrong > 0 {
        failures.push(format!("{wrong} responses had the wrong status"));
    }
    if dropped > 0 {
        failures.push(format!("{dropped} connections were dropped"));
    }
    if lost > 0 {
        failures.push(format!(
            "{lost} accepted requests were lost in the shutdown"
        ));
    }
    match exit {
        Some(e) if e.success() => {}
        Some(e) => failures.push(format!("the server exited with {e} after SIGTERM")),
        None => failures.push("the server did not exit within 40 s of SIGTERM".to_string()),
    }
    if failures.is_empty() {
        println!("soak: passed");
    } else {
        for f in &failures {
            eprintln!("soak: FAILED: {f}");
        }
        std::process::exit(1);
    }
}
