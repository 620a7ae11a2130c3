//! The flight-condition cache: computed results by [`CacheKey`], bounded in entries and in
//! bytes, with an optional time to live, computing each key once however many requests ask
//! for it at the same time.

pub mod key;

pub use key::{BodyDigest, CacheKey};

use crate::wire::result::MixingDocument;
use crate::wire::result_writer::write_document;
use axum::body::Bytes;
use lru::LruCache;
use mixlogic_core::MixingReport;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock, PoisonError};
use std::time::{Duration, Instant};
use tokio::sync::OnceCell;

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
        write_document(&mut written, &MixingDocument::new(&self.report))?;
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

/// Counts kept outside the lock, for the metrics.
#[derive(Debug, Default)]
struct CacheStats {
    hits: AtomicU64,
    misses: AtomicU64,
    computations: AtomicU64,
}

/// A snapshot of the cache's counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CacheSnapshot {
    /// Lookups answered from the cache (including requests that waited for another
    /// request's computation of the same key).
    pub hits: u64,
    /// Lookups that computed the result.
    pub misses: u64,
    /// Entries removed to make room or because their time to live ran out, and results
    /// too large to be held at all.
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

/// A result as held, with what the limits need.
#[derive(Debug)]
struct Held {
    result: Arc<CachedResult>,
    /// [`CachedResult::weight`], taken once when stored.
    weight_bytes: u64,
    /// When the time to live runs out; `None` without one.
    expires_at: Option<Instant>,
}

/// The result being computed for one key, which later requests for the key wait on.
type Computation = Arc<OnceCell<Arc<CachedResult>>>;

/// What the cache's lock guards: the results from least to most recently used, their byte
/// total, and the keys being computed now.
#[derive(Debug)]
struct Shelf {
    results: LruCache<CacheKey, Held>,
    bytes: u64,
    evictions: u64,
    computing: HashMap<CacheKey, Computation>,
}

impl Shelf {
    /// The result under `key`, now the most recently used; an expired one is removed.
    /// `now` is `None` when entries never expire.
    fn get(&mut self, key: &CacheKey, now: Option<Instant>) -> Option<Arc<CachedResult>> {
        let held = self.results.get(key)?;
        let expired = held
            .expires_at
            .zip(now)
            .is_some_and(|(expires_at, now)| now >= expires_at);
        if !expired {
            return Some(Arc::clone(&held.result));
        }
        if let Some(expired) = self.results.pop(key) {
            self.bytes -= expired.weight_bytes;
            self.evictions += 1;
        }
        None
    }

    /// Holds `result` under `key`, evicting the least recently used entries until both limits
    /// hold. Returns the evicted results, to be dropped once the lock is released. A result
    /// larger than the byte limit on its own is not held (and counts as evicted).
    fn store(
        &mut self,
        key: CacheKey,
        result: Arc<CachedResult>,
        limits: &CacheLimits,
        now: Option<Instant>,
    ) -> Vec<Held> {
        let weight_bytes = result.weight();
        let mut evicted = Vec::new();
        if weight_bytes > limits.max_bytes {
            self.evictions += 1;
            return evicted;
        }
        if let Some(replaced) = self.results.pop(&key) {
            self.bytes -= replaced.weight_bytes;
            evicted.push(replaced);
        }
        while self.results.len() as u64 >= limits.max_entries
            || self.bytes + weight_bytes > limits.max_bytes
        {
            let Some((_, oldest)) = self.results.pop_lru() else {
                break;
            };
            self.bytes -= oldest.weight_bytes;
            self.evictions += 1;
            evicted.push(oldest);
        }
        let expires_at = limits.time_to_live.zip(now).map(|(ttl, now)| now + ttl);
        self.results.put(
            key,
            Held {
                result,
                weight_bytes,
                expires_at,
            },
        );
        self.bytes += weight_bytes;
        evicted
    }
}

/// The cache of computed results: least recently used entries go first once either limit
/// is reached, and each key is computed once however many requests ask for it together.
///
/// One mutex guards the whole cache. What it guards takes a hash lookup and a relink of the
/// recency list, tens of nanoseconds against the tens of microseconds a request takes, so
/// workers rarely meet at it; evicted results are freed after it is released.
#[derive(Debug)]
pub struct ResultCache {
    limits: CacheLimits,
    shelf: Mutex<Shelf>,
    /// The key each body digest names, least recently used first, at most
    /// `limits.max_entries` of them. A key outlives its result harmlessly: a hit then finds
    /// no result and the body is parsed.
    bodies: Mutex<LruCache<BodyDigest, CacheKey>>,
    stats: CacheStats,
}

/// Locks `mutex`. The cache's state is consistent between any two statements that can
/// panic, so a panic elsewhere while it was held leaves nothing to repair.
fn lock<T>(mutex: &Mutex<T>) -> MutexGuard<'_, T> {
    mutex.lock().unwrap_or_else(PoisonError::into_inner)
}

impl ResultCache {
    /// An empty cache within `limits` (each limit at least 1).
    pub fn new(limits: CacheLimits) -> Self {
        let limits = CacheLimits {
            max_entries: limits.max_entries.max(1),
            max_bytes: limits.max_bytes.max(1),
            time_to_live: limits.time_to_live,
        };
        Self {
            limits,
            shelf: Mutex::new(Shelf {
                results: LruCache::unbounded(),
                bytes: 0,
                evictions: 0,
                computing: HashMap::new(),
            }),
            bodies: Mutex::new(LruCache::unbounded()),
            stats: CacheStats::default(),
        }
    }

    /// The time that decides expiry, when entries expire at all.
    fn now(&self) -> Option<Instant> {
        self.limits.time_to_live.map(|_| Instant::now())
    }

    /// The cached result under `key`, if any (not counted as a hit).
    pub fn get(&self, key: &CacheKey) -> Option<Arc<CachedResult>> {
        let now = self.now();
        lock(&self.shelf).get(key, now)
    }

    /// The key a body with digest `body` was found to have, if remembered.
    pub fn key_of_body(&self, body: &BodyDigest) -> Option<CacheKey> {
        lock(&self.bodies).get(body).copied()
    }

    /// Remembers that a body with digest `body` has the key `key`.
    pub fn remember_body(&self, body: BodyDigest, key: CacheKey) {
        let mut bodies = lock(&self.bodies);
        bodies.put(body, key);
        while bodies.len() as u64 > self.limits.max_entries {
            bodies.pop_lru();
        }
    }

    /// The cached result under `key`, counted as a hit when found.
    pub fn hit(&self, key: &CacheKey) -> Option<Arc<CachedResult>> {
        let result = self.get(key)?;
        self.stats.hits.fetch_add(1, Ordering::Relaxed);
        Some(result)
    }

    /// The result under `key`: cached, or computed by `compute` and cached. Requests for a
    /// key being computed wait for that computation and count as hits. A failed computation
    /// is not cached; a request that was waiting for it then computes in turn.
    pub async fn get_or_compute<E>(
        &self,
        key: CacheKey,
        compute: impl FnOnce() -> Result<CachedResult, E>,
    ) -> Result<Lookup, E> {
        let computation = {
            let mut shelf = lock(&self.shelf);
            if let Some(result) = shelf.get(&key, self.now()) {
                drop(shelf);
                self.stats.hits.fetch_add(1, Ordering::Relaxed);
                return Ok(Lookup::Hit(result));
            }
            Arc::clone(shelf.computing.entry(key).or_default())
        };
        let mut computed_here = false;
        let outcome = computation
            .get_or_try_init(|| {
                computed_here = true;
                self.stats.computations.fetch_add(1, Ordering::Relaxed);
                std::future::ready(compute().map(Arc::new))
            })
            .await
            .map(Arc::clone);
        if !computed_here {
            // Only the request that ran the computation can see it fail.
            self.stats.hits.fetch_add(1, Ordering::Relaxed);
            return outcome.map(Lookup::Hit);
        }
        let evicted = {
            let mut shelf = lock(&self.shelf);
            if shelf
                .computing
                .get(&key)
                .is_some_and(|current| Arc::ptr_eq(current, &computation))
            {
                shelf.computing.remove(&key);
            }
            match &outcome {
                Ok(result) => shelf.store(key, Arc::clone(result), &self.limits, self.now()),
                Err(_) => Vec::new(),
            }
        };
        drop(evicted);
        let result = outcome?;
        self.stats.misses.fetch_add(1, Ordering::Relaxed);
        Ok(Lookup::Miss(result))
    }

    /// The cache's counts now.
    pub fn snapshot(&self) -> CacheSnapshot {
        let (entries, bytes, evictions) = {
            let shelf = lock(&self.shelf);
            (shelf.results.len() as u64, shelf.bytes, shelf.evictions)
        };
        let stats = &self.stats;
        CacheSnapshot {
            hits: stats.hits.load(Ordering::Relaxed),
            misses: stats.misses.load(Ordering::Relaxed),
            evictions,
            computations: stats.computations.load(Ordering::Relaxed),
            entries,
            bytes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::parse::parse_problem;
    use crate::wire::request::MixingRequest;
    use mixlogic_core::compute;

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
        let snapshot = cache.snapshot();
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
        let snapshot = cache.snapshot();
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
            assert!(cache.hit(&key).is_some());
        }
        for step in 4..8 {
            let (key, value) = result(100_000.0 + f64::from(step));
            let lookup = cache.get_or_compute(key, || Ok::<_, ()>(value)).await;
            assert!(matches!(lookup, Ok(Lookup::Miss(_))));
        }
        cache.snapshot();
        for step in 4..8 {
            let (key, _) = result(100_000.0 + f64::from(step));
            assert!(cache.get(&key).is_some(), "result {step} was not kept");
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
        assert!(cache.get(&key).is_some());
        tokio::time::sleep(Duration::from_millis(200)).await;
        assert!(cache.get(&key).is_none());
        let snapshot = cache.snapshot();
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
        assert_eq!(failed.err(), Some("no"));
        let lookup = cache.get_or_compute(key, || Ok::<_, &str>(value)).await;
        assert!(matches!(lookup, Ok(Lookup::Miss(_))));
        assert_eq!(cache.snapshot().computations, 2);
    }
}
