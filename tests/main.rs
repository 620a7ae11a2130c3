//! The integration tests, built as one binary so that the service, faer and tokio are linked
//! once, not once per file: each file of `tests/` is a module of it, sharing `common`.
//!
//!     cargo test --test integration              # all of them
//!     cargo test --test integration http_batch   # one file's

mod common;

mod allocation;
mod allocation_oracle;
mod architecture;
mod bad_input;
mod container;
mod fixtures;
mod formats;
mod http_allocation;
mod http_api;
mod http_batch;
mod http_effectiveness;
mod http_fuzz;
mod http_openapi;
mod http_trajectory;
mod properties;
mod trajectory;
