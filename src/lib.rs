//! mixlogic: flight-vehicle mixing-logic (control-allocation) matrices, after Flixan's
//! effector combination logic, as an HTTP service and a command line.
//!
//! The maths is the `mixlogic_core` crate (vehicle model, effectiveness, pseudo-inverse,
//! diagnostics, saturation, allocation, trajectory continuity, text formats; no I/O). This
//! crate is everything around it:
//!
//! - [`wire`]: the v1 JSON contract: request documents, their conversion into the core's
//!   checked types, and every response document.
//! - [`cache`]: the flight-condition cache of results and its canonical key.
//! - [`http`]: the HTTP service (`mixlogic serve`): routes, errors, metrics, OpenAPI.
//! - [`cli`]: the `mixlogic compute` command.
//! - [`config`], [`telemetry`], [`startup`]: the service's settings, logging and lifecycle.
//! - [`healthcheck`]: `mixlogic healthcheck`, the container's probe of `/healthz`.
//! - [`allocator`]: how long mimalloc keeps freed memory.

pub mod allocator;
pub mod cache;
pub mod cli;
pub mod config;
pub mod healthcheck;
pub mod http;
pub mod startup;
pub mod telemetry;
pub mod wire;
