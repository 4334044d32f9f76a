//! mtsp: the min-max multi-depot multiple TSP, as a library and an HTTP service.
//!
//! Dependencies point one way: `api → jobs → solver`. `solver` is pure and synchronous; `jobs`
//! runs solves on a blocking pool and keeps their state; `api` is the axum layer. `wire` holds the
//! JSON forms shared by the API and the CLI; `instances` reads benchmark files and generates
//! problems.

pub mod api;
pub mod bench;
pub mod cli;
pub mod config;
pub mod draw;
pub mod geojson;
pub mod instances;
pub mod jobs;
pub mod server;
pub mod solver;
pub mod telemetry;
pub mod wire;
