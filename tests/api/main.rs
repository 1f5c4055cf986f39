//! The HTTP service end to end: the real server on port 0, reqwest as the client.

mod access_keys;
mod bad_input;
mod batch;
mod cli_equality;
mod endpoints;
mod helpers;
mod obstacles;
mod openapi;
mod operations;
mod policy;
mod viewer;
mod world_frame;
