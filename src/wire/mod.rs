//! The v1 JSON contract: request documents, their parsing into the domain with JSON-pointer
//! faults, and result documents.

pub mod batch;
pub mod merge_patch;
pub mod parse;
pub mod request;
pub mod response;
pub mod rules;
pub mod unique_value;
