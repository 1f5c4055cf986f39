//! The HTTP service end to end: the real server on port 0, reqwest as the client.
//!
//! One binary for the whole suite (zero2prod's layout); the helpers it shares
//! with `tests/load.rs` and `tests/cli.rs` (`spawn_app`, `assert_problem`, the
//! `cli!` runner) are the `common` crate in `tests/common/`.

mod access_keys;
mod bad_input;
mod batch;
mod cli_equality;
mod endpoints;
mod moving;
mod obstacles;
mod openapi;
mod operations;
mod policy;
mod viewer;
mod world_frame;
