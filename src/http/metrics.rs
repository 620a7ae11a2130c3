//! Request metrics and their Prometheus text exposition (format 0.0.4).

use super::AppState;
use crate::cache::CacheSnapshot;
use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::sync::Mutex;
use std::time::Instant;

/// Upper bounds of the latency histogram's buckets, seconds.
const BUCKETS: [f64; 14] = [
    0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 5.0,
];

/// The route label of a request that matched no route.
const UNMATCHED: &str = "unmatched";

/// Counts and latencies of one route and status.
#[derive(Debug, Clone, Default)]
struct Series {
    /// Requests per bucket (not cumulative); the last counts those beyond every bound.
    buckets: [u64; BUCKETS.len() + 1],
    /// Sum of latencies, seconds.
    sum: f64,
    /// Requests.
    count: u64,
}

/// Request counts and latency histograms by route and status.
#[derive(Debug, Default)]
pub struct Metrics {
    series: Mutex<BTreeMap<String, BTreeMap<u16, Series>>>,
}

impl Metrics {
    /// Records one answered request of `route` with `status` that took `seconds`.
    pub fn record(&self, route: &str, status: u16, seconds: f64) {
        let bucket = BUCKETS
            .iter()
            .position(|bound| seconds <= *bound)
            .unwrap_or(BUCKETS.len());
        let mut series = self
            .series
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if !series.contains_key(route) {
            series.insert(route.to_string(), BTreeMap::new());
        }
        if let Some(statuses) = series.get_mut(route) {
            let entry = statuses.entry(status).or_default();
            entry.buckets[bucket] += 1;
            entry.sum += seconds;
            entry.count += 1;
        }
    }

    /// The exposition text of the request metrics and of `cache`.
    pub fn render(&self, cache: &CacheSnapshot) -> String {
        let series = self
            .series
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone();
        let mut text = String::new();
        // Writing to a String cannot fail.
        let _ = write_requests(&mut text, &series);
        let _ = write_cache(&mut text, cache);
        text
    }
}

fn escape(label: &str) -> String {
    label
        .replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

fn write_requests(
    text: &mut String,
    series: &BTreeMap<String, BTreeMap<u16, Series>>,
) -> std::fmt::Result {
    writeln!(
        text,
        "# HELP mixlogic_http_requests_total HTTP requests answered, by route and status."
    )?;
    writeln!(text, "# TYPE mixlogic_http_requests_total counter")?;
    for (route, statuses) in series {
        for (status, entry) in statuses {
            writeln!(
                text,
                "mixlogic_http_requests_total{{route=\"{}\",status=\"{status}\"}} {}",
                escape(route),
                entry.count
            )?;
        }
    }
    writeln!(
        text,
        "# HELP mixlogic_http_request_duration_seconds Time from receiving a request to its \
         response, by route and status, seconds."
    )?;
    writeln!(
        text,
        "# TYPE mixlogic_http_request_duration_seconds histogram"
    )?;
    for (route, statuses) in series {
        let route = escape(route);
        for (status, entry) in statuses {
            let labels = format!("route=\"{route}\",status=\"{status}\"");
            let mut cumulative = 0;
            for (bound, count) in BUCKETS.iter().zip(entry.buckets) {
                cumulative += count;
                writeln!(
                    text,
                    "mixlogic_http_request_duration_seconds_bucket{{{labels},le=\"{bound}\"}} {cumulative}"
                )?;
            }
            writeln!(
                text,
                "mixlogic_http_request_duration_seconds_bucket{{{labels},le=\"+Inf\"}} {}",
                entry.count
            )?;
            writeln!(
                text,
                "mixlogic_http_request_duration_seconds_sum{{{labels}}} {}",
                entry.sum
            )?;
            writeln!(
                text,
                "mixlogic_http_request_duration_seconds_count{{{labels}}} {}",
                entry.count
            )?;
        }
    }
    Ok(())
}

fn write_cache(text: &mut String, cache: &CacheSnapshot) -> std::fmt::Result {
    let CacheSnapshot {
        hits,
        misses,
        evictions,
        computations,
        entries,
        bytes,
    } = cache;
    let metrics = [
        (
            "mixlogic_cache_hits_total",
            "counter",
            "MixingService served from the cache.",
            hits,
        ),
        (
            "mixlogic_cache_misses_total",
            "counter",
            "MixingService computed because they were not cached.",
            misses,
        ),
        (
            "mixlogic_cache_evictions_total",
            "counter",
            "Cached results removed for room or at the end of their time to live.",
            evictions,
        ),
        (
            "mixlogic_computations_total",
            "counter",
            "Mixing computations run, successful or not.",
            computations,
        ),
        (
            "mixlogic_cache_entries",
            "gauge",
            "MixingService held in the cache.",
            entries,
        ),
        (
            "mixlogic_cache_bytes",
            "gauge",
            "Bytes held in the cache (documents and reports, estimated).",
            bytes,
        ),
    ];
    for (name, kind, help, value) in metrics {
        writeln!(text, "# HELP {name} {help}")?;
        writeln!(text, "# TYPE {name} {kind}")?;
        writeln!(text, "{name} {value}")?;
    }
    Ok(())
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
        let metrics = Metrics::default();
        metrics.record("/v1/mixing", 200, 0.0002);
        metrics.record("/v1/mixing", 200, 0.003);
        metrics.record("/v1/mixing", 200, 100.0);
        metrics.record("/v1/mixing", 422, 0.0001);
        let text = metrics.render(&CacheSnapshot {
            hits: 1,
            misses: 2,
            evictions: 3,
            computations: 4,
            entries: 5,
            bytes: 6,
        });
        let lines: Vec<&str> = text.lines().collect();
        for expected in [
            r#"mixlogic_http_requests_total{route="/v1/mixing",status="200"} 3"#,
            r#"mixlogic_http_requests_total{route="/v1/mixing",status="422"} 1"#,
            r#"mixlogic_http_request_duration_seconds_bucket{route="/v1/mixing",status="200",le="0.0001"} 0"#,
            r#"mixlogic_http_request_duration_seconds_bucket{route="/v1/mixing",status="200",le="0.00025"} 1"#,
            r#"mixlogic_http_request_duration_seconds_bucket{route="/v1/mixing",status="200",le="0.005"} 2"#,
            r#"mixlogic_http_request_duration_seconds_bucket{route="/v1/mixing",status="200",le="5"} 2"#,
            r#"mixlogic_http_request_duration_seconds_bucket{route="/v1/mixing",status="200",le="+Inf"} 3"#,
            r#"mixlogic_http_request_duration_seconds_count{route="/v1/mixing",status="200"} 3"#,
            "mixlogic_cache_hits_total 1",
            "mixlogic_cache_evictions_total 3",
            "mixlogic_cache_bytes 6",
        ] {
            assert!(lines.contains(&expected), "missing {expected}\n{text}");
        }
    }

    #[test]
    fn labels_are_escaped() {
        assert_eq!(escape("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
    }
}
