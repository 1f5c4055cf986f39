//! The settings of `pedplan serve`: one clap struct, every flag with an
//! environment-variable equivalent, so the same binary is configured by flags
//! on a laptop and by `env:` in a container.
//!
//! Sizes (`1MiB`, `512KiB`, `2000000`) and durations (`30s`, `500ms`, `2m`) are
//! parsed here, at the edge, into plain numbers.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use clap::{Args, ValueEnum};

use crate::api::DEFAULT_BATCH_LIMIT;

/// Most optimiser queries one batch may hold by default (docs/model.md §11.6).
pub const DEFAULT_BATCH_OPTIMIZER_LIMIT: usize = 256;

/// How log lines are written to stderr.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LogFormat {
    /// Human-readable lines.
    Text,
    /// One JSON object per line, for log collectors.
    Json,
}

/// `pedplan serve`: the HTTP API of docs/model.md §11.
#[derive(Debug, Clone, Args)]
pub struct ServeArgs {
    /// Address to listen on (HOST:PORT; port 0 picks a free one).
    #[arg(long, env = "PEDPLAN_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,

    /// Folder of policy models (`<id>.onnx` + `<id>.json` model cards); every model in it is loaded at start.
    #[arg(long, env = "PEDPLAN_MODELS", default_value = "models")]
    pub models: PathBuf,

    /// Model id that serves requests which name none (default: `default` if loaded, else the only model).
    #[arg(long, env = "PEDPLAN_DEFAULT_MODEL")]
    pub default_model: Option<String>,

    /// ONNX Runtime shared library (default: the project's `.ort/` copy, then beside the executable, then the system path).
    #[arg(long, env = "ORT_DYLIB_PATH")]
    pub ort_library: Option<PathBuf>,

    /// ONNX Runtime sessions per model, i.e. policy inferences that may run at once (default: the number of CPUs).
    #[arg(long, env = "PEDPLAN_SESSIONS")]
    pub sessions: Option<usize>,

    /// Largest request body of the single-query endpoints, e.g. `1MiB`, `64KiB`, `100000`.
    #[arg(long, env = "PEDPLAN_BODY_LIMIT", default_value = "1MiB", value_parser = parse_bytes)]
    pub body_limit: usize,

    /// Largest request body of `POST /v1/plan/batch` (a full batch of 10 000 queries is several MiB).
    #[arg(long, env = "PEDPLAN_BATCH_BODY_LIMIT", default_value = "16MiB", value_parser = parse_bytes)]
    pub batch_body_limit: usize,

    /// Most queries in one `POST /v1/plan/batch`.
    #[arg(long, env = "PEDPLAN_BATCH_LIMIT", default_value_t = DEFAULT_BATCH_LIMIT)]
    pub batch_limit: usize,

    /// Most queries with `"planner": "optimizer"` in one `POST /v1/plan/batch` (each costs about a thousand policy queries).
    #[arg(long, env = "PEDPLAN_BATCH_OPTIMIZER_LIMIT", default_value_t = DEFAULT_BATCH_OPTIMIZER_LIMIT)]
    pub batch_optimizer_limit: usize,

    /// Longest time a request may take before it is answered 503, e.g. `30s`, `500ms`, `2m`.
    #[arg(long, env = "PEDPLAN_REQUEST_TIMEOUT", default_value = "30s", value_parser = parse_duration)]
    pub request_timeout: Duration,

    /// A connection that has not sent a whole request head within this time is closed (also the longest wait for the next request on a keep-alive HTTP/1 connection).
    #[arg(long, env = "PEDPLAN_HEADER_TIMEOUT", default_value = "10s", value_parser = parse_duration)]
    pub header_timeout: Duration,

    /// A keep-alive connection with no request in flight and no traffic for this long is closed.
    #[arg(long, env = "PEDPLAN_IDLE_TIMEOUT", default_value = "60s", value_parser = parse_duration)]
    pub idle_timeout: Duration,

    /// Most client connections open at once; past it a new connection gets a 503 and is closed. The open-file limit is raised to fit.
    #[arg(long, env = "PEDPLAN_MAX_CONNECTIONS", default_value_t = 4096, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub max_connections: u32,

    /// File of access keys, one a line (`#` comments and blank lines ignored); with it every /v1 request needs `Authorization: Bearer <key>`.
    #[arg(long, env = "PEDPLAN_API_KEYS_FILE")]
    pub api_keys_file: Option<PathBuf>,

    /// Log format on stderr (the level is set by `RUST_LOG`, default `info`).
    #[arg(long, env = "PEDPLAN_LOG_FORMAT", value_enum, default_value = "text")]
    pub log_format: LogFormat,

    /// Origins allowed by CORS, comma-separated (`*` for any); empty: no CORS headers.
    #[arg(long, env = "PEDPLAN_CORS_ORIGINS", value_delimiter = ',', num_args = 0..)]
    pub cors_origins: Vec<String>,
}

impl ServeArgs {
    /// The settings a test server uses: port 0 on loopback, the given models folder.
    pub fn for_tests(models: impl Into<PathBuf>) -> Self {
        ServeArgs {
            addr: SocketAddr::from(([127, 0, 0, 1], 0)),
            models: models.into(),
            default_model: None,
            ort_library: None,
            sessions: None,
            body_limit: 1 << 20,
            batch_body_limit: 16 << 20,
            batch_limit: DEFAULT_BATCH_LIMIT,
            batch_optimizer_limit: DEFAULT_BATCH_OPTIMIZER_LIMIT,
            request_timeout: Duration::from_secs(30),
            header_timeout: Duration::from_secs(10),
            idle_timeout: Duration::from_secs(60),
            max_connections: 4096,
            api_keys_file: None,
            log_format: LogFormat::Text,
            cors_origins: Vec::new(),
        }
    }
}

/// `pedplan healthcheck`: asks a running server's `/healthz` (for Docker's
/// `HEALTHCHECK`, where no curl is installed).
#[derive(Debug, Clone, Args)]
pub struct HealthcheckArgs {
    /// Address of the server (a wildcard host such as 0.0.0.0 is asked on loopback).
    #[arg(long, env = "PEDPLAN_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,

    /// Give up after this long, e.g. `2s`.
    #[arg(long, default_value = "2s", value_parser = parse_duration)]
    pub timeout: Duration,
}

/// Parses a byte size: a plain number of bytes, or a number with one of the
/// suffixes `B`, `KB`, `KiB`, `MB`, `MiB`, `GB`, `GiB` (case-insensitive).
pub fn parse_bytes(s: &str) -> Result<usize, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let factor: f64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "kb" => 1e3,
        "kib" | "k" => 1024.0,
        "mb" => 1e6,
        "mib" | "m" => 1024.0 * 1024.0,
        "gb" => 1e9,
        "gib" | "g" => 1024.0 * 1024.0 * 1024.0,
        other => {
            return Err(format!(
                "unknown size unit {other:?}; write e.g. 1MiB, 512KiB or a number of bytes"
            ));
        }
    };
    let value: f64 = num
        .parse()
        .map_err(|_| format!("{s:?} is not a size; write e.g. 1MiB, 512KiB or 1048576"))?;
    let bytes = (value * factor).round();
    if !(1.0..=usize::MAX as f64).contains(&bytes) {
        return Err(format!("{s:?} must be at least one byte"));
    }
    Ok(bytes as usize)
}

/// Parses a duration: a number with `ms`, `s`, `m` or `h` (a bare number is seconds).
pub fn parse_duration(s: &str) -> Result<Duration, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let value: f64 = num
        .parse()
        .map_err(|_| format!("{s:?} is not a duration; write e.g. 30s, 500ms or 2m"))?;
    let seconds = match unit.trim() {
        "" | "s" => value,
        "ms" => value / 1e3,
        "m" | "min" => value * 60.0,
        "h" => value * 3600.0,
        other => {
            return Err(format!(
                "unknown duration unit {other:?}; write e.g. 30s, 500ms or 2m"
            ));
        }
    };
    if !(seconds > 0.0 && seconds < 1e9) {
        return Err(format!("{s:?} must be a positive duration"));
    }
    Ok(Duration::from_secs_f64(seconds))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_read_with_binary_and_decimal_suffixes() {
        assert_eq!(parse_bytes("1MiB"), Ok(1 << 20));
        assert_eq!(parse_bytes("64 KiB"), Ok(65536));
        assert_eq!(parse_bytes("2MB"), Ok(2_000_000));
        assert_eq!(parse_bytes("100000"), Ok(100_000));
        assert!(parse_bytes("1 parsec").is_err());
        assert!(parse_bytes("0").is_err());
    }

    #[test]
    fn durations_are_read_in_milliseconds_seconds_and_minutes() {
        assert_eq!(parse_duration("30s"), Ok(Duration::from_secs(30)));
        assert_eq!(parse_duration("250ms"), Ok(Duration::from_millis(250)));
        assert_eq!(parse_duration("2m"), Ok(Duration::from_secs(120)));
        assert_eq!(parse_duration("5"), Ok(Duration::from_secs(5)));
        assert!(parse_duration("-1s").is_err());
        assert!(parse_duration("soon").is_err());
    }
}
