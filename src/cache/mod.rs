//! The flight-condition cache: computed results by [`CacheKey`], bounded in entries and in
//! bytes, with an optional time to live, computing each key once however many requests ask
//! for it at the same time.

pub mod key;

pub use key::{BodyDigest, CacheKey};

use crate::domain::MixingReport;
use crate::wire::result::MixingDocument;
use axum::body::Bytes;
use moka::future::Cache;
use moka::notification::RemovalCause;
use moka::policy::EvictionPolicy;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

/// Limits of a [`ResultCache`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CacheLimits {
    /// Most entries held at once (at least 1).
    pub max_entries: u64,
    /// Most bytes held at once, as estimated by [`CachedResult::weight`] (at least 1).
    pub max_bytes: u64,
    /// How long an entry lives after it was computed; `None`: until evicted for room.
    pub time_to_live: Option<Duration>,
}

/// One computed result.
#[derive(Debug)]
pub struct CachedResult {
    /// The JSON result document, without the `cache_key` and `cached` members that every
    /// response adds; written the first time a response needs it, since a batch point (or a
    /// text rendering) never does.
    document: OnceLock<Bytes>,
    /// The computed report: the source of every representation.
    pub report: MixingReport,
}

/// Bytes a serialized number takes in a result document, about (shortest round-trip form
/// and a separator).
const DOCUMENT_BYTES_PER_NUMBER: usize = 22;
/// Bytes an output takes in a result document's `outputs`, about.
const DOCUMENT_BYTES_PER_OUTPUT: usize = 160;
/// Bytes of a result document beyond its matrices and outputs, about.
const DOCUMENT_BYTES_OTHER: usize = 1536;

impl CachedResult {
    /// The entry of `report`; its document is written on first use.
    pub fn new(report: MixingReport) -> Self {
        Self {
            document: OnceLock::new(),
            report,
        }
    }

    /// The JSON result document, written now if this is its first use.
    pub fn document(&self) -> Result<&Bytes, serde_json::Error> {
        if let Some(document) = self.document.get() {
            return Ok(document);
        }
        // Written into a buffer of the estimated size, which is usually large enough: growing
        // one by doubling from empty copies the document several times over.
        let mut written = Vec::with_capacity(self.document_estimate());
        serde_json::to_writer(&mut written, &MixingDocument::new(&self.report))?;
        Ok(self.document.get_or_init(|| Bytes::from(written)))
    }

    /// The size of the JSON result document, estimated from the report's sizes, bytes.
    fn document_estimate(&self) -> usize {
        let mixing = &self.report.mixing;
        let numbers = [
            &mixing.matrix,
            &mixing.normalized,
            &mixing.effectiveness.matrix,
        ]
        .iter()
        .map(|matrix| matrix.nrows() * matrix.ncols())
        .sum::<usize>();
        numbers * DOCUMENT_BYTES_PER_NUMBER
            + mixing.effectiveness.outputs.len() * DOCUMENT_BYTES_PER_OUTPUT
            + DOCUMENT_BYTES_OTHER
    }

    /// The entry's size in bytes: the document plus an estimate of the report's heap and
    /// inline size (its matrices, effector names, warnings, saturation checks and
    /// reconfiguration).
    pub fn weight(&self) -> u64 {
        let report = &self.report;
        let mixing = &report.mixing;
        let float = std::mem::size_of::<f64>();
        let matrices = [
            &mixing.matrix,
            &mixing.normalized,
            &mixing.effectiveness.matrix,
        ]
        .iter()
        .map(|matrix| matrix.nrows() * matrix.ncols() * float)
        .sum::<usize>();
        let outputs = mixing
            .effectiveness
            .outputs
            .iter()
            .map(|output| std::mem::size_of_val(output) + output.effector_name.len())
            .sum::<usize>();
        let diagnostics = &mixing.diagnostics;
        let vectors = (diagnostics.rank.singular_values.len()
            + diagnostics.max_demand.len()
            + diagnostics.limiting_output.len())
            * float;
        let saturation = report
            .saturation
            .iter()
            .map(|check| {
                std::mem::size_of_val(check)
                    + (check.demand.len()
                        + check.commands.len()
                        + check.utilization.len()
                        + check.saturated.len()
                        + check.achieved.len())
                        * float
            })
            .sum::<usize>();
        let reconfiguration = report.reconfiguration.as_ref().map_or(0, |reconfigured| {
            let r = &reconfigured.reconfiguration;
            let w = &reconfigured.weights;
            std::mem::size_of_val(reconfigured)
                + (r.normalized.nrows() * r.normalized.ncols() * 2
                    + r.diagnostics.rank.singular_values.len()
                    + r.diagnostics.max_demand.len()
                    + r.diagnostics.limiting_output.len()
                    + r.disturbance.len()
                    + r.offset_normalized.len()
                    + r.offset_commands.len()
                    + w.effector_weights().len()
                    + w.dof_weights().len())
                    * float
                + std::mem::size_of_val(r.states.as_slice())
        });
        let texts = report.name.len()
            + report.title.len()
            + report.warnings.iter().map(String::len).sum::<usize>();
        // The document may not be written yet, and the weight must not change once the entry
        // is in: it counts by an estimate from the report's sizes (the capacity the document
        // is written into).
        let document = self.document_estimate();
        let total = std::mem::size_of::<Self>()
            + document
            + matrices
            + outputs
            + vectors
            + saturation
            + reconfiguration
            + texts;
        total as u64
    }
}

/// Counts kept by the cache, for the metrics.
#[derive(Debug, Default)]
pub struct CacheStats {
    hits: AtomicU64,
    misses: AtomicU64,
    evictions: AtomicU64,
    computations: AtomicU64,
    bytes: AtomicU64,
}

/// A snapshot of the cache's counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CacheSnapshot {
    /// Lookups answered from the cache (including requests that waited for another
    /// request's computation of the same key).
    pub hits: u64,
    /// Lookups that computed the result.
    pub misses: u64,
    /// Entries removed to make room or because their time to live ran out.
    pub evictions: u64,
    /// Computations run, successful or not.
    pub computations: u64,
    /// Entries held.
    pub entries: u64,
    /// Bytes held, as estimated by [`CachedResult::weight`].
    pub bytes: u64,
}

/// The outcome of [`ResultCache::get_or_compute`].
#[derive(Debug)]
pub enum Lookup {
    /// The result was cached (or being computed by another request, which this one joined).
    Hit(Arc<CachedResult>),
    /// This request computed the result, and it is now cached.
    Miss(Arc<CachedResult>),
}

/// The cache of computed results.
#[derive(Debug, Clone)]
pub struct ResultCache {
    entries: Cache<CacheKey, Arc<CachedResult>>,
    /// The key of every body seen lately, as many as there are entries at most (each some
    /// hundred bytes, not counted in the byte limit).
    bodies: Cache<BodyDigest, CacheKey>,
    stats: Arc<CacheStats>,
}

impl ResultCache {
    /// An empty cache within `limits`.
    ///
    /// moka bounds one weight, so both limits are folded into it: the weight is the byte
    /// size, but never less than `max_bytes / max_entries`. The weights then sum to at most
    /// `max_bytes`, which keeps the bytes within `max_bytes` and the entries within
    /// `max_entries`. (Weights are `u32`: when that floor exceeds 2³¹ bytes, weights and
    /// capacity count in units of as many bytes as bring it below.)
    ///
    /// Eviction is least recently used. moka's default, TinyLFU, refuses a new key while
    /// the cache is full of keys asked for as often: a trajectory tool that moves on to a new
    /// trajectory and repeats it would find it never cached. With LRU the trajectory last
    /// computed is the one kept.
    pub fn new(limits: CacheLimits) -> Self {
        let max_bytes = limits.max_bytes.max(1);
        let floor = max_bytes / limits.max_entries.max(1);
        let unit = floor.div_ceil(1 << 31).max(1);
        let stats = Arc::new(CacheStats::default());
        let listener_stats = Arc::clone(&stats);
        let mut builder = Cache::builder()
            .max_capacity(max_bytes / unit)
            .eviction_policy(EvictionPolicy::lru())
            .weigher(move |_key: &CacheKey, value: &Arc<CachedResult>| {
                u32::try_from(value.weight().max(floor).div_ceil(unit)).unwrap_or(u32::MAX)
            })
            .eviction_listener(
                move |_key: Arc<CacheKey>, value: Arc<CachedResult>, cause: RemovalCause| {
                    listener_stats
                        .bytes
                        .fetch_sub(value.weight(), Ordering::Relaxed);
                    if cause.was_evicted() {
                        listener_stats.evictions.fetch_add(1, Ordering::Relaxed);
                    }
                },
            );
        if let Some(time_to_live) = limits.time_to_live {
            builder = builder.time_to_live(time_to_live);
        }
        let mut bodies = Cache::builder().max_capacity(limits.max_entries.max(1));
        if let Some(time_to_live) = limits.time_to_live {
            bodies = bodies.time_to_live(time_to_live);
        }
        Self {
            entries: builder.build(),
            bodies: bodies.build(),
            stats,
        }
    }

    /// The cached result of `key`, if any. Counts as neither hit nor miss.
    pub async fn get(&self, key: &CacheKey) -> Option<Arc<CachedResult>> {
        self.entries.get(key).await
    }

    /// The key of a request body whose problem was keyed before, if it is remembered.
    pub async fn key_of_body(&self, body: &BodyDigest) -> Option<CacheKey> {
        self.bodies.get(body).await
    }

    /// Remembers that the body `body` has the key `key`.
    pub async fn remember_body(&self, body: BodyDigest, key: CacheKey) {
        self.bodies.insert(body, key).await;
    }

    /// The cached result of `key`, if any, counted as a hit when there is one.
    pub async fn hit(&self, key: &CacheKey) -> Option<Arc<CachedResult>> {
        let result = self.entries.get(key).await?;
        self.stats.hits.fetch_add(1, Ordering::Relaxed);
        Some(result)
    }

    /// The cached result of `key`, or the result of `compute` (then cached). Concurrent
    /// calls for one key run `compute` once; the others wait for it and count as hits. A
    /// failed computation is not cached, and every waiting call gets its error.
    pub async fn get_or_compute<E>(
        &self,
        key: CacheKey,
        compute: impl FnOnce() -> Result<CachedResult, E>,
    ) -> Result<Lookup, Arc<E>>
    where
        E: Send + Sync + 'static,
    {
        let stats = &self.stats;
        let entry = self
            .entries
            .entry(key)
            .or_try_insert_with(async {
                stats.computations.fetch_add(1, Ordering::Relaxed);
                let result = compute()?;
                stats.bytes.fetch_add(result.weight(), Ordering::Relaxed);
                Ok(Arc::new(result))
            })
            .await?;
        if entry.is_fresh() {
            stats.misses.fetch_add(1, Ordering::Relaxed);
            Ok(Lookup::Miss(entry.into_value()))
        } else {
            stats.hits.fetch_add(1, Ordering::Relaxed);
            Ok(Lookup::Hit(entry.into_value()))
        }
    }

    /// The counts now, after the cache's pending evictions were carried out.
    pub async fn snapshot(&self) -> CacheSnapshot {
        self.entries.run_pending_tasks().await;
        let stats = &self.stats;
        CacheSnapshot {
            hits: stats.hits.load(Ordering::Relaxed),
            misses: stats.misses.load(Ordering::Relaxed),
            evictions: stats.evictions.load(Ordering::Relaxed),
            computations: stats.computations.load(Ordering::Relaxed),
            entries: self.entries.entry_count(),
            bytes: stats.bytes.load(Ordering::Relaxed),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::compute;
    use crate::wire::parse::parse_problem;
    use crate::wire::request::MixingRequest;

    /// A result of the first example with its vehicle mass set to `mass`, and its key.
    fn result(mass: f64) -> (CacheKey, CachedResult) {
        let mut request: serde_json::Value =
            serde_json::from_str(include_str!("../../fixtures/multi_boost_6dof.request.json"))
                .unwrap();
        request["vehicle"]["mass"] = serde_json::json!(mass);
        let problem =
            parse_problem::<MixingRequest>(&serde_json::to_vec(&request).unwrap()).expect("valid");
        let report = compute(&problem).expect("computes");
        (CacheKey::of(&problem), CachedResult::new(report))
    }

    async fn fill(cache: &ResultCache, count: u32) {
        for step in 0..count {
            let (key, value) = result(100_000.0 + f64::from(step));
            let lookup = cache
                .get_or_compute(key, || Ok::<_, ()>(value))
                .await
                .expect("computes");
            assert!(matches!(lookup, Lookup::Miss(_)));
        }
    }

    #[tokio::test]
    async fn bytes_stay_within_the_byte_limit() {
        let weight = result(1.0).1.weight();
        let cache = ResultCache::new(CacheLimits {
            max_entries: 1_000,
            max_bytes: 3 * weight + weight / 2,
            time_to_live: None,
        });
        fill(&cache, 10).await;
        let snapshot = cache.snapshot().await;
        assert!(snapshot.entries <= 3, "{snapshot:?}");
        assert!(snapshot.bytes <= 3 * weight + weight / 2, "{snapshot:?}");
        assert_eq!(snapshot.evictions, 10 - snapshot.entries, "{snapshot:?}");
        assert_eq!(snapshot.computations, 10);
    }

    #[tokio::test]
    async fn entries_stay_within_the_entry_limit() {
        let cache = ResultCache::new(CacheLimits {
            max_entries: 4,
            max_bytes: 1 << 40,
            time_to_live: None,
        });
        fill(&cache, 12).await;
        let snapshot = cache.snapshot().await;
        assert!(snapshot.entries <= 4, "{snapshot:?}");
        assert_eq!(snapshot.evictions, 12 - snapshot.entries, "{snapshot:?}");
    }

    #[tokio::test]
    async fn a_full_cache_keeps_the_results_computed_last() {
        let cache = ResultCache::new(CacheLimits {
            max_entries: 4,
            max_bytes: 1 << 40,
            time_to_live: None,
        });
        // The first four, asked for twice, then four new ones: the new ones are kept.
        fill(&cache, 4).await;
        for step in 0..4 {
            let (key, _) = result(100_000.0 + f64::from(step));
            assert!(cache.hit(&key).await.is_some());
        }
        for step in 4..8 {
            let (key, value) = result(100_000.0 + f64::from(step));
            let lookup = cache.get_or_compute(key, || Ok::<_, ()>(value)).await;
            assert!(matches!(lookup, Ok(Lookup::Miss(_))));
        }
        cache.snapshot().await;
        for step in 4..8 {
            let (key, _) = result(100_000.0 + f64::from(step));
            assert!(
                cache.get(&key).await.is_some(),
                "result {step} was not kept"
            );
        }
    }

    #[tokio::test]
    async fn entries_expire_after_their_time_to_live() {
        let cache = ResultCache::new(CacheLimits {
            max_entries: 10,
            max_bytes: 1 << 30,
            time_to_live: Some(Duration::from_millis(50)),
        });
        let (key, value) = result(1.0);
        cache
            .get_or_compute(key, || Ok::<_, ()>(value))
            .await
            .expect("computes");
        assert!(cache.get(&key).await.is_some());
        tokio::time::sleep(Duration::from_millis(200)).await;
        assert!(cache.get(&key).await.is_none());
        let snapshot = cache.snapshot().await;
        assert_eq!(
            (snapshot.entries, snapshot.bytes, snapshot.evictions),
            (0, 0, 1)
        );
    }

    #[tokio::test]
    async fn failures_are_not_cached() {
        let cache = ResultCache::new(CacheLimits {
            max_entries: 10,
            max_bytes: 1 << 30,
            time_to_live: None,
        });
        let (key, value) = result(1.0);
        let failed = cache
            .get_or_compute(key, || Err::<CachedResult, _>("no"))
            .await;
        assert_eq!(failed.err().as_deref(), Some(&"no"));
        let lookup = cache.get_or_compute(key, || Ok::<_, &str>(value)).await;
        assert!(matches!(lookup, Ok(Lookup::Miss(_))));
        assert_eq!(cache.snapshot().await.computations, 2);
    }
}
