//! mtsp: the min-max multi-depot multiple TSP as an HTTP service and a command line.
//!
//! Dependencies point one way: `api → jobs → mtsp_solver`. The solver is its own crate, pure and
//! synchronous; `jobs` runs solves on a blocking pool and keeps their state; `api` is the axum
//! layer. `wire` holds the JSON forms and the one decoder shared by the API and the CLI;
//! `instances` reads benchmark files and generates problems.

#![forbid(unsafe_code)]

pub mod api;
pub mod auth;
pub mod bench;
pub mod cli;
pub mod config;
pub mod draw;
pub mod geojson;
pub mod healthcheck;
pub mod instances;
pub mod jobs;
pub mod server;
pub mod telemetry;
pub mod wire;
