//! The settings of `mixlogic serve`, from flags and environment variables.

use crate::cache::CacheLimits;
use clap::{Args, ValueEnum};
use std::net::SocketAddr;
use std::time::Duration;

/// Default listening address.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8080";
/// Default most cached results.
pub const DEFAULT_CACHE_MAX_ENTRIES: u64 = 50_000;
/// Default most cached bytes: 256 MiB.
pub const DEFAULT_CACHE_MAX_BYTES: u64 = 256 * 1024 * 1024;
/// Default largest request body: 1 MiB.
pub const DEFAULT_BODY_LIMIT_BYTES: usize = 1024 * 1024;
/// Default largest batch request body (`POST /v1/mixing/batch`): 64 MiB.
pub const DEFAULT_BATCH_BODY_LIMIT_BYTES: usize = 64 * 1024 * 1024;
/// Largest request head (request line and headers, and the trailers of a chunked body),
/// bytes: 64 KiB, eight times the 8 KiB most servers allow (hyper's own bound is its input
/// buffer, about 400 kB). A longer head is answered 431 Request Header Fields Too Large by
/// the HTTP layer, and the connection closed.
pub const MAX_REQUEST_HEAD_BYTES: usize = 64 * 1024;
/// Default time a request may take, body upload included: 10 s.
pub const DEFAULT_REQUEST_TIMEOUT_MS: u64 = 10_000;
/// Default most requests served at once; further ones are refused with 503.
pub const DEFAULT_MAX_CONCURRENT_REQUESTS: usize = 1024;

/// How log lines are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LogFormat {
    /// One JSON object per line (for log collectors).
    Json,
    /// Human-readable lines.
    Pretty,
}

/// `mixlogic serve` flags; each also reads an environment variable.
#[derive(Debug, Clone, Args)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, env = "MIXLOGIC_ADDR", default_value = DEFAULT_ADDR)]
    pub addr: SocketAddr,
    /// Most results held in the cache.
    #[arg(long, env = "MIXLOGIC_CACHE_MAX_ENTRIES", default_value_t = DEFAULT_CACHE_MAX_ENTRIES,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub cache_max_entries: u64,
    /// Most bytes held in the cache (documents plus reports, estimated).
    #[arg(long, env = "MIXLOGIC_CACHE_MAX_BYTES", default_value_t = DEFAULT_CACHE_MAX_BYTES,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub cache_max_bytes: u64,
    /// Seconds a cached result lives; absent: until evicted for room.
    #[arg(long, env = "MIXLOGIC_CACHE_TTL_SECONDS",
          value_parser = clap::value_parser!(u64).range(1..))]
    pub cache_ttl_seconds: Option<u64>,
    /// Largest accepted request body, bytes; larger ones get 413.
    #[arg(long, env = "MIXLOGIC_BODY_LIMIT_BYTES", default_value_t = DEFAULT_BODY_LIMIT_BYTES)]
    pub body_limit_bytes: usize,
    /// Largest accepted batch request body, bytes; larger ones get 413.
    #[arg(long, env = "MIXLOGIC_BATCH_BODY_LIMIT_BYTES", default_value_t = DEFAULT_BATCH_BODY_LIMIT_BYTES)]
    pub batch_body_limit_bytes: usize,
    /// Milliseconds a request may take, body upload included; slower ones get 408.
    #[arg(long, env = "MIXLOGIC_REQUEST_TIMEOUT_MS", default_value_t = DEFAULT_REQUEST_TIMEOUT_MS,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub request_timeout_ms: u64,
    /// Most requests served at once; further ones get 503 with Retry-After.
    #[arg(long, env = "MIXLOGIC_MAX_CONCURRENT_REQUESTS",
          default_value_t = DEFAULT_MAX_CONCURRENT_REQUESTS)]
    pub max_concurrent_requests: usize,
    /// Origins allowed to call the API from a browser (CORS), comma-separated; `*` allows
    /// any. Absent: no CORS headers.
    #[arg(long, env = "MIXLOGIC_CORS_ALLOW_ORIGINS", value_delimiter = ',')]
    pub cors_allow_origins: Vec<String>,
    /// Log line format.
    #[arg(long, env = "MIXLOGIC_LOG_FORMAT", value_enum, default_value = "json")]
    pub log_format: LogFormat,
    /// Log filter: a level (`info`) or per-target levels (`warn,mixlogic=debug`).
    #[arg(long, env = "MIXLOGIC_LOG", default_value = "info")]
    pub log_level: String,
}

/// What the service needs to know to build its router.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Config {
    /// Bounds of the result cache.
    pub cache: CacheLimits,
    /// Largest accepted request body, bytes.
    pub body_limit_bytes: usize,
    /// Largest accepted batch request body, bytes.
    pub batch_body_limit_bytes: usize,
    /// Time a request may take, body upload included.
    pub request_timeout: Duration,
    /// Most requests served at once.
    pub max_concurrent_requests: usize,
    /// CORS: the allowed origins; empty: no CORS headers; `*`: any origin.
    pub cors_allow_origins: Vec<String>,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            cache: CacheLimits {
                max_entries: DEFAULT_CACHE_MAX_ENTRIES,
                max_bytes: DEFAULT_CACHE_MAX_BYTES,
                time_to_live: None,
            },
            body_limit_bytes: DEFAULT_BODY_LIMIT_BYTES,
            batch_body_limit_bytes: DEFAULT_BATCH_BODY_LIMIT_BYTES,
            request_timeout: Duration::from_millis(DEFAULT_REQUEST_TIMEOUT_MS),
            max_concurrent_requests: DEFAULT_MAX_CONCURRENT_REQUESTS,
            cors_allow_origins: Vec::new(),
        }
    }
}

impl From<&ServeArgs> for Config {
    fn from(args: &ServeArgs) -> Self {
        Self {
            cache: CacheLimits {
                max_entries: args.cache_max_entries,
                max_bytes: args.cache_max_bytes,
                time_to_live: args.cache_ttl_seconds.map(Duration::from_secs),
            },
            body_limit_bytes: args.body_limit_bytes,
            batch_body_limit_bytes: args.batch_body_limit_bytes,
            request_timeout: Duration::from_millis(args.request_timeout_ms),
            max_concurrent_requests: args.max_concurrent_requests,
            cors_allow_origins: args.cors_allow_origins.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Command {
        #[command(flatten)]
        serve: ServeArgs,
    }

    #[test]
    fn flag_defaults_equal_the_config_defaults() {
        let command = Command::try_parse_from(["serve"]).expect("defaults parse");
        assert_eq!(command.serve.addr.to_string(), DEFAULT_ADDR);
        assert_eq!(Config::from(&command.serve), Config::default());
    }

    #[test]
    fn flags_reach_the_config() {
        let command = Command::try_parse_from([
            "serve",
            "--cache-max-entries",
            "7",
            "--cache-ttl-seconds",
            "60",
            "--cors-allow-origins",
            "https://a.test,https://b.test",
            "--request-timeout-ms",
            "250",
        ])
        .expect("flags parse");
        let config = Config::from(&command.serve);
        assert_eq!(config.cache.max_entries, 7);
        assert_eq!(config.cache.time_to_live, Some(Duration::from_secs(60)));
        assert_eq!(
            config.cors_allow_origins,
            ["https://a.test", "https://b.test"]
        );
        assert_eq!(config.request_timeout, Duration::from_millis(250));
        assert!(Command::try_parse_from(["serve", "--cache-max-entries", "0"]).is_err());
    }
}
