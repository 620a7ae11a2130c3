//! Request metrics and their exposition, by the `prometheus-client` crate (OpenMetrics text,
//! which Prometheus scrapes): request counts and latency histograms by route and status, and
//! the cache's counters and gauges read at each scrape.

use super::AppState;
use crate::cache::CacheSnapshot;
use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;
use prometheus_client::collector::Collector;
use prometheus_client::encoding::{DescriptorEncoder, EncodeLabelSet, EncodeMetric};
use prometheus_client::metrics::counter::{ConstCounter, Counter};
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::ConstGauge;
use prometheus_client::metrics::histogram::Histogram;
use prometheus_client::registry::Registry;
use std::time::Instant;

/// The media type of the exposition.
pub const CONTENT_TYPE: &str = "application/openmetrics-text; version=1.0.0; charset=utf-8";

/// Upper bounds of the latency histogram's buckets, seconds.
const BUCKETS: [f64; 14] = [
    0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 5.0,
];

/// The route label of a request that matched no route.
const UNMATCHED: &str = "unmatched";

/// The labels of a request's series. `route` is a route template of the router (or
/// [`UNMATCHED`]), never a path a client sent, so the label values are a small fixed set.
#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct RequestLabels {
    route: String,
    status: u16,
}

fn latency_histogram() -> Histogram {
    Histogram::new(BUCKETS)
}

/// Request counts and latency histograms by route and status, and the cache's figures.
#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    requests: Family<RequestLabels, Counter>,
    durations: Family<RequestLabels, Histogram, fn() -> Histogram>,
}

impl Metrics {
    /// Metrics whose cache figures are `cache()` at each scrape.
    pub fn new(cache: impl Fn() -> CacheSnapshot + Send + Sync + 'static) -> Self {
        let mut registry = Registry::default();
        let requests = Family::<RequestLabels, Counter>::default();
        let durations = Family::<RequestLabels, Histogram, fn() -> Histogram>::new_with_constructor(
            latency_histogram,
        );
        registry.register(
            "mixlogic_http_requests",
            "HTTP requests answered, by route and status",
            requests.clone(),
        );
        registry.register(
            "mixlogic_http_request_duration_seconds",
            "Time from receiving a request to its response, by route and status, seconds",
            durations.clone(),
        );
        registry.register_collector(Box::new(CacheCollector(Box::new(cache))));
        Self {
            registry,
            requests,
            durations,
        }
    }

    /// Records one answered request of `route` with `status` that took `seconds`.
    pub fn record(&self, route: &str, status: u16, seconds: f64) {
        let labels = RequestLabels {
            route: route.to_string(),
            status,
        };
        self.requests.get_or_create(&labels).inc();
        self.durations.get_or_create(&labels).observe(seconds);
    }

    /// The exposition text.
    pub fn render(&self) -> Result<String, std::fmt::Error> {
        let mut text = String::new();
        prometheus_client::encoding::text::encode(&mut text, &self.registry)?;
        Ok(text)
    }
}

/// The cache's figures, read when scraped.
struct CacheCollector(Box<dyn Fn() -> CacheSnapshot + Send + Sync>);

impl std::fmt::Debug for CacheCollector {
    fn fmt(&self, formatter: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        formatter.write_str("CacheCollector")
    }
}

impl Collector for CacheCollector {
    fn encode(&self, mut encoder: DescriptorEncoder) -> Result<(), std::fmt::Error> {
        let CacheSnapshot {
            hits,
            misses,
            evictions,
            computations,
            entries,
            bytes,
        } = (self.0)();
        for (name, help, value) in [
            ("mixlogic_cache_hits", "Results served from the cache", hits),
            (
                "mixlogic_cache_misses",
                "Results computed because they were not cached",
                misses,
            ),
            (
                "mixlogic_cache_evictions",
                "Cached results removed for room or at the end of their time to live",
                evictions,
            ),
            (
                "mixlogic_computations",
                "Mixing computations run, successful or not",
                computations,
            ),
        ] {
            let counter = ConstCounter::new(value);
            counter.encode(encoder.encode_descriptor(
                name,
                help,
                None,
                counter.metric_type(),
            )?)?;
        }
        for (name, help, value) in [
            (
                "mixlogic_cache_entries",
                "Results held in the cache",
                entries,
            ),
            (
                "mixlogic_cache_bytes",
                "Bytes held in the cache (documents and reports, estimated)",
                bytes,
            ),
        ] {
            let gauge = ConstGauge::new(value);
            gauge.encode(encoder.encode_descriptor(name, help, None, gauge.metric_type())?)?;
        }
        Ok(())
    }
}

/// Middleware: records every request's route, status and latency.
pub async fn track(State(state): State<AppState>, request: Request, next: Next) -> Response {
    let started = Instant::now();
    let route = request.extensions().get::<MatchedPath>().cloned();
    let response = next.run(request).await;
    state.metrics.record(
        route.as_ref().map_or(UNMATCHED, MatchedPath::as_str),
        response.status().as_u16(),
        started.elapsed().as_secs_f64(),
    );
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histograms_are_cumulative_and_labelled() {
        let metrics = Metrics::new(|| CacheSnapshot {
            hits: 1,
            misses: 2,
            evictions: 3,
            computations: 4,
            entries: 5,
            bytes: 6,
        });
        metrics.record("/v1/mixing", 200, 0.0002);
        metrics.record("/v1/mixing", 200, 0.003);
        metrics.record("/v1/mixing", 200, 100.0);
        metrics.record("/v1/mixing", 422, 0.0001);
        let text = metrics.render().expect("exposition");
        let lines: Vec<&str> = text.lines().collect();
        for expected in [
            r#"mixlogic_http_requests_total{route="/v1/mixing",status="200"} 3"#,
            r#"mixlogic_http_requests_total{route="/v1/mixing",status="422"} 1"#,
            r#"mixlogic_http_request_duration_seconds_bucket{le="0.0001",route="/v1/mixing",status="200"} 0"#,
            r#"mixlogic_http_request_duration_seconds_bucket{le="0.00025",route="/v1/mixing",status="200"} 1"#,
            r#"mixlogic_http_request_duration_seconds_bucket{le="0.005",route="/v1/mixing",status="200"} 2"#,
            r#"mixlogic_http_request_duration_seconds_bucket{le="5.0",route="/v1/mixing",status="200"} 2"#,
            r#"mixlogic_http_request_duration_seconds_bucket{le="+Inf",route="/v1/mixing",status="200"} 3"#,
            r#"mixlogic_http_request_duration_seconds_count{route="/v1/mixing",status="200"} 3"#,
            "# TYPE mixlogic_http_requests counter",
            "# TYPE mixlogic_http_request_duration_seconds histogram",
            "mixlogic_cache_hits_total 1",
            "mixlogic_cache_evictions_total 3",
            "mixlogic_cache_bytes 6",
            "# EOF",
        ] {
            assert!(lines.contains(&expected), "missing {expected}\n{text}");
        }
    }
}
