//! mixlogic: flight-vehicle mixing-logic (control-allocation) matrices, after Flixan's
//! effector combination logic.
//!
//! - [`domain`]: the pure core (vehicle model, effectiveness, pseudo-inverse, diagnostics,
//!   saturation). No I/O.
//! - [`wire`]: the v1 JSON contract: request and result documents and their conversion to
//!   and from the domain.
//! - [`cli`]: the `mixlogic compute` command.
//! - [`format`]: text renderings of a result (Flixan listing, CSV, MATLAB).
//! - [`cache`]: the flight-condition cache of results and its canonical key.
//! - [`http`]: the HTTP service (`mixlogic serve`): routes, errors, metrics, OpenAPI.
//! - [`config`], [`telemetry`], [`startup`]: the service's settings, logging and lifecycle.
//! - [`healthcheck`]: `mixlogic healthcheck`, the container's probe of `/healthz`.

pub mod cache;
pub mod cli;
pub mod config;
pub mod healthcheck;
pub mod http;
pub mod startup;
pub mod telemetry;
pub mod wire;
