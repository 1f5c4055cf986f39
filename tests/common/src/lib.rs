//! The helpers shared by pedplan's integration tests and examples, in one place:
//!
//! - [`app`] — the real server on `127.0.0.1:0` and a client for it ([`spawn_app`]);
//! - [`problem`] — checks of RFC 9457 problem documents ([`assert_problem`], [`pointers`]);
//! - [`requests`] — request bodies several suites send ([`path_json`]);
//! - [`cli`] — the `pedplan` binary run as a user runs it ([`cli!`](crate::cli!));
//! - [`optimizer_cases`] — the optimiser's seeded random problems, for
//!   `tests/optimizer.rs` and `examples/optimizer_check.rs`.
//!
//! Why a crate (a dev-dependency and workspace member at `tests/common/`) rather than
//! the usual `tests/common/mod.rs`: the code that shares these helpers is a folder
//! suite (`tests/api/main.rs`), top-level test files (`tests/load.rs`, which must be
//! its own binary because it reads process-wide figures; `tests/cli.rs`;
//! `tests/optimizer.rs`) and an example. A `mod common;` line reaches `tests/common/`
//! only from a top-level test file; the folder suite and the example would need
//! `#[path]`. As a crate, every test and example says `use common::…` the same way,
//! the helpers compile once, and none needs `allow(dead_code)` for the helpers it
//! does not use.

pub mod app;
pub mod cli;
pub mod optimizer_cases;
pub mod problem;
pub mod requests;

pub use app::{
    FIXTURE_SEED, TestApp, build_app, models_dir, spawn_app, spawn_app_with, spawn_app_with_models,
    spawn_app_without_models,
};
pub use cli::{Cli, Run};
pub use problem::{assert_problem, pointers};
pub use requests::path_json;
