//! The flight-condition cache: computed values by [`CacheKey`], bounded in entries and in
//! bytes, with an optional time to live, computing each key once however many requests ask
//! for it at the same time.
//!
//! The cache knows nothing of what it holds beyond its size ([`Weigh`]): the service stores
//! [`CachedResult`]s, a report and the document bytes its writer makes.

mod entry;
pub mod key;

pub use entry::{CachedResult, Members};
pub use key::{CacheKey, KeyHasher};

use lru::LruCache;
use std::collections::HashMap;
use std::hash::BuildHasher;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};
use tokio::sync::OnceCell;

/// What a cached value costs the byte limit.
pub trait Weigh {
    /// The value's size in bytes, as counted against [`CacheLimits::max_bytes`]. It may
    /// change while the value is held (a result writes its document on first use) only if
    /// whoever changes it then calls [`ResultCache::reweigh`].
    fn weight_bytes(&self) -> u64;
}

/// Limits of a [`ResultCache`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CacheLimits {
    /// Most entries held at once (at least 1).
    pub max_entries: u64,
    /// Most bytes held at once, as the values [`Weigh`] themselves (at least 1).
    pub max_bytes: u64,
    /// How long an entry lives after it was computed; `None`: until evicted for room.
    pub time_to_live: Option<Duration>,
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
    /// Lookups that computed the value.
    pub misses: u64,
    /// Entries removed to make room or because their time to live ran out, and values too
    /// large to be held at all.
    pub evictions: u64,
    /// Computations run, successful or not.
    pub computations: u64,
    /// Entries held.
    pub entries: u64,
    /// Bytes held, as the values weigh themselves.
    pub bytes: u64,
}

/// The outcome of [`ResultCache::get_or_compute`].
#[derive(Debug)]
pub enum Lookup<V> {
    /// The value was cached (or being computed by another request, which this one joined).
    Hit(Arc<V>),
    /// This request computed the value, and it is now cached.
    Miss(Arc<V>),
}

impl<V> Lookup<V> {
    /// The value, and whether it came from the cache.
    pub fn into_parts(self) -> (Arc<V>, bool) {
        match self {
            Lookup::Hit(value) => (value, true),
            Lookup::Miss(value) => (value, false),
        }
    }
}

/// A value as held, with what the limits need.
#[derive(Debug)]
struct Held<V> {
    value: Arc<V>,
    /// [`Weigh::weight_bytes`], taken once when stored.
    weight_bytes: u64,
    /// When the time to live runs out; `None` without one.
    expires_at: Option<Instant>,
}

/// The value being computed for one key, which later requests for the key wait on.
type Computation<V> = Arc<OnceCell<Arc<V>>>;

/// What the cache's lock guards: the values from least to most recently used, their byte
/// total, and the keys being computed now.
#[derive(Debug)]
struct Contents<V> {
    values: LruCache<CacheKey, Held<V>, KeyHasher>,
    bytes: u64,
    evictions: u64,
    computing: HashMap<CacheKey, Computation<V>, KeyHasher>,
}

impl<V: Weigh> Contents<V> {
    /// The value under `key`, now the most recently used; an expired one is removed.
    /// `now` is `None` when entries never expire.
    fn get(&mut self, key: &CacheKey, now: Option<Instant>) -> Option<Arc<V>> {
        let held = self.values.get(key)?;
        let expired = held
            .expires_at
            .zip(now)
            .is_some_and(|(expires_at, now)| now >= expires_at);
        if !expired {
            return Some(Arc::clone(&held.value));
        }
        if let Some(expired) = self.values.pop(key) {
            self.bytes -= expired.weight_bytes;
            self.evictions += 1;
        }
        None
    }

    /// Holds `value` under `key`, evicting the least recently used entries until both limits
    /// hold. Returns the evicted values, to be dropped once the lock is released. A value
    /// larger than the byte limit on its own is not held (and counts as evicted).
    fn store(
        &mut self,
        key: CacheKey,
        value: Arc<V>,
        limits: &CacheLimits,
        now: Option<Instant>,
    ) -> Vec<Held<V>> {
        let weight_bytes = value.weight_bytes();
        let mut evicted = Vec::new();
        if weight_bytes > limits.max_bytes {
            self.evictions += 1;
            return evicted;
        }
        if let Some(replaced) = self.values.pop(&key) {
            self.bytes -= replaced.weight_bytes;
            evicted.push(replaced);
        }
        while self.values.len() as u64 >= limits.max_entries
            || self.bytes + weight_bytes > limits.max_bytes
        {
            let Some(oldest) = self.evict_oldest() else {
                break;
            };
            evicted.push(oldest);
        }
        let expires_at = limits.time_to_live.zip(now).map(|(ttl, now)| now + ttl);
        self.values.put(
            key,
            Held {
                value,
                weight_bytes,
                expires_at,
            },
        );
        self.bytes += weight_bytes;
        evicted
    }
}

impl<V: Weigh> Contents<V> {
    /// Takes the weight of the value under `key` again, then evicts the least recently used
    /// values until the byte limit holds (the value itself last, when it alone is over the
    /// limit). Returns the evicted values, to be dropped once the lock is released; nothing
    /// when `key` is not held.
    fn reweigh(&mut self, key: &CacheKey, limits: &CacheLimits) -> Vec<Held<V>> {
        let mut evicted = Vec::new();
        let Some(held) = self.values.peek_mut(key) else {
            return evicted;
        };
        let weight_bytes = held.value.weight_bytes();
        self.bytes = self.bytes - held.weight_bytes + weight_bytes;
        held.weight_bytes = weight_bytes;
        while self.bytes > limits.max_bytes {
            let Some(oldest) = self.evict_oldest() else {
                break;
            };
            evicted.push(oldest);
        }
        evicted
    }

    /// Removes the least recently used value, counted as evicted; `None` when empty.
    fn evict_oldest(&mut self) -> Option<Held<V>> {
        let (_, oldest) = self.values.pop_lru()?;
        self.bytes -= oldest.weight_bytes;
        self.evictions += 1;
        Some(oldest)
    }
}

/// The cache of computed values: least recently used entries go first once either limit
/// is reached, and each key is computed once however many requests ask for it together.
///
/// One mutex guards the whole cache. What it guards takes a hash lookup and a relink of the
/// recency list, tens of nanoseconds against the tens of microseconds a request takes, so
/// workers rarely meet at it; evicted values are freed after it is released.
///
/// Beside the values it remembers what a request body seen before names, an `R` given by
/// the caller (its key, and whatever else answering it needs), so that the body need not be
/// parsed again. A body is looked up by its fingerprint, a 64-bit hash seeded when the
/// cache is made (`S`, foldhash's by default), and taken for the remembered one only when
/// it is byte for byte the body remembered, which the cache keeps: a body never seen, such
/// as every new flight condition, costs the fingerprint alone, a body seen before the
/// fingerprint and a comparison, and two bodies sharing a fingerprint cost a parse, never a
/// wrong answer. The remembered bodies take at most a [`REMEMBERED_BODIES_SHARE`]th of the
/// byte limit, beyond it.
#[derive(Debug)]
pub struct ResultCache<V, R = CacheKey, S = foldhash::quality::RandomState> {
    limits: CacheLimits,
    contents: Mutex<Contents<V>>,
    /// What each body fingerprint names, with the body it was remembered for, least
    /// recently used first, within `limits.max_entries` of them and
    /// [`RememberedBodies::max_bytes`] of their bytes. A key outlives its value harmlessly: a
    /// hit then finds no value and the body is parsed.
    bodies: Mutex<RememberedBodies<R>>,
    fingerprints: S,
    stats: CacheStats,
}

/// The share of [`CacheLimits::max_bytes`] that remembered request bodies may take on top of
/// it: an eighth. A result document is several times its request's size (`multi_boost_6dof`:
/// a 3.9 kB body, a 12 kB document), and a body is remembered only once its result was
/// served from the cache.
pub const REMEMBERED_BODIES_SHARE: u64 = 8;

/// The request bodies the cache remembers, by fingerprint, and their byte total.
#[derive(Debug)]
struct RememberedBodies<R> {
    by_fingerprint: LruCache<u64, (Arc<[u8]>, R), KeyHasher>,
    bytes: u64,
    max_entries: u64,
    max_bytes: u64,
}

impl<R> RememberedBodies<R> {
    /// Remembers `body` as naming `named` under `fingerprint` (in place of any body there),
    /// then forgets the least recently used bodies until both limits hold. A body larger than
    /// the byte limit on its own is not remembered. Returns what it replaced and forgot, to
    /// be dropped once the lock is released.
    fn put(&mut self, fingerprint: u64, body: Arc<[u8]>, named: R) -> Vec<(Arc<[u8]>, R)> {
        let length = body.len() as u64;
        if length > self.max_bytes {
            return vec![(body, named)];
        }
        let mut forgotten = Vec::new();
        if let Some(replaced) = self.by_fingerprint.put(fingerprint, (body, named)) {
            self.bytes -= replaced.0.len() as u64;
            forgotten.push(replaced);
        }
        self.bytes += length;
        while self.by_fingerprint.len() as u64 > self.max_entries || self.bytes > self.max_bytes {
            let Some((_, oldest)) = self.by_fingerprint.pop_lru() else {
                break;
            };
            self.bytes -= oldest.0.len() as u64;
            forgotten.push(oldest);
        }
        forgotten
    }
}

/// Locks `mutex`. The cache's state is consistent between any two statements that can
/// panic, so a panic elsewhere while it was held leaves nothing to repair.
fn lock<T>(mutex: &Mutex<T>) -> MutexGuard<'_, T> {
    mutex.lock().unwrap_or_else(PoisonError::into_inner)
}

impl<V: Weigh, R: Clone, S: BuildHasher + Default> ResultCache<V, R, S> {
    /// An empty cache within `limits` (each limit at least 1).
    pub fn new(limits: CacheLimits) -> Self {
        let limits = CacheLimits {
            max_entries: limits.max_entries.max(1),
            max_bytes: limits.max_bytes.max(1),
            time_to_live: limits.time_to_live,
        };
        Self {
            limits,
            contents: Mutex::new(Contents {
                values: LruCache::unbounded_with_hasher(KeyHasher::default()),
                bytes: 0,
                evictions: 0,
                computing: HashMap::with_hasher(KeyHasher::default()),
            }),
            bodies: Mutex::new(RememberedBodies {
                by_fingerprint: LruCache::unbounded_with_hasher(KeyHasher::default()),
                bytes: 0,
                max_entries: limits.max_entries,
                max_bytes: (limits.max_bytes / REMEMBERED_BODIES_SHARE).max(1),
            }),
            fingerprints: S::default(),
            stats: CacheStats::default(),
        }
    }

    /// The time that decides expiry, when entries expire at all.
    fn now(&self) -> Option<Instant> {
        self.limits.time_to_live.map(|_| Instant::now())
    }

    /// Counts the value under `key` by its weight now, after it changed (see
    /// [`Weigh::weight_bytes`]), evicting the least recently used values if it grew past the
    /// byte limit; nothing when `key` is not held (evicted meanwhile).
    pub fn reweigh(&self, key: &CacheKey) {
        let evicted = lock(&self.contents).reweigh(key, &self.limits);
        drop(evicted);
    }

    /// The cached value under `key`, if any (not counted as a hit).
    pub fn get(&self, key: &CacheKey) -> Option<Arc<V>> {
        let now = self.now();
        lock(&self.contents).get(key, now)
    }

    /// What `body` was found to name, if it is remembered: its fingerprint is, and it is
    /// byte for byte the body remembered under it (compared after the lock is released).
    pub fn remembered_body(&self, body: &[u8]) -> Option<R> {
        let fingerprint = self.fingerprints.hash_one(body);
        let (remembered, named) = lock(&self.bodies)
            .by_fingerprint
            .get(&fingerprint)
            .cloned()?;
        (*remembered == *body).then_some(named)
    }

    /// Remembers that `body` names `named` (in place of a body that shares its fingerprint),
    /// keeping a copy of it, made before the lock is taken.
    pub fn remember_body(&self, body: &[u8], named: R) {
        let fingerprint = self.fingerprints.hash_one(body);
        let body = Arc::from(body);
        let forgotten = lock(&self.bodies).put(fingerprint, body, named);
        drop(forgotten);
    }

    /// Whether a value is cached under `key` (not counted, its recency unchanged).
    pub fn contains(&self, key: &CacheKey) -> bool {
        let now = self.now();
        lock(&self.contents)
            .values
            .peek(key)
            .is_some_and(|held| held.expires_at.zip(now).is_none_or(|(at, now)| now < at))
    }

    /// The cached value under `key`, counted as a hit when found.
    pub fn hit(&self, key: &CacheKey) -> Option<Arc<V>> {
        let value = self.get(key)?;
        self.stats.hits.fetch_add(1, Ordering::Relaxed);
        Some(value)
    }

    /// The value under `key`: cached, or computed by `compute` and cached. Requests for a
    /// key being computed wait for that computation and count as hits. A failed computation
    /// is not cached; a request that was waiting for it then computes in turn.
    pub async fn get_or_compute<E>(
        &self,
        key: CacheKey,
        compute: impl FnOnce() -> Result<V, E>,
    ) -> Result<Lookup<V>, E> {
        let computation = {
            let mut contents = lock(&self.contents);
            if let Some(value) = contents.get(&key, self.now()) {
                drop(contents);
                self.stats.hits.fetch_add(1, Ordering::Relaxed);
                return Ok(Lookup::Hit(value));
            }
            Arc::clone(contents.computing.entry(key).or_default())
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
            let mut contents = lock(&self.contents);
            if contents
                .computing
                .get(&key)
                .is_some_and(|current| Arc::ptr_eq(current, &computation))
            {
                contents.computing.remove(&key);
            }
            match &outcome {
                Ok(value) => contents.store(key, Arc::clone(value), &self.limits, self.now()),
                Err(_) => Vec::new(),
            }
        };
        drop(evicted);
        let value = outcome?;
        self.stats.misses.fetch_add(1, Ordering::Relaxed);
        Ok(Lookup::Miss(value))
    }

    /// The cache's counts now.
    pub fn snapshot(&self) -> CacheSnapshot {
        let (entries, bytes, evictions) = {
            let contents = lock(&self.contents);
            (
                contents.values.len() as u64,
                contents.bytes,
                contents.evictions,
            )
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

    /// A value of a stated weight.
    #[derive(Debug, PartialEq)]
    struct Weighing(u64);

    impl Weigh for Weighing {
        fn weight_bytes(&self) -> u64 {
            self.0
        }
    }

    /// The key of the `index`-th distinct value of a test.
    fn key(index: u32) -> CacheKey {
        CacheKey::from_digest(*blake3::hash(&index.to_le_bytes()).as_bytes())
    }

    fn cache(max_entries: u64, max_bytes: u64) -> ResultCache<Weighing> {
        ResultCache::new(CacheLimits {
            max_entries,
            max_bytes,
            time_to_live: None,
        })
    }

    /// Computes the values `indices`, each of weight `weight`, each a miss.
    async fn fill(cache: &ResultCache<Weighing>, indices: std::ops::Range<u32>, weight: u64) {
        for index in indices {
            let lookup = cache
                .get_or_compute(key(index), || Ok::<_, ()>(Weighing(weight)))
                .await
                .expect("computes");
            assert!(matches!(lookup, Lookup::Miss(_)), "value {index}");
        }
    }

    /// A value that grows while held, as a result writing its document.
    #[derive(Debug)]
    struct Growing(std::sync::atomic::AtomicU64);

    impl Weigh for Growing {
        fn weight_bytes(&self) -> u64 {
            self.0.load(Ordering::Relaxed)
        }
    }

    /// Reweighing counts a value by its weight now and evicts the least recently used
    /// others (and at last the value itself) until the byte limit holds; an absent key
    /// changes nothing.
    #[tokio::test]
    async fn a_value_that_grows_is_counted_when_reweighed() {
        let cache: ResultCache<Growing> = ResultCache::new(CacheLimits {
            max_entries: 100,
            max_bytes: 1_000,
            time_to_live: None,
        });
        let mut values = Vec::new();
        for index in 0..4 {
            let lookup = cache
                .get_or_compute(key(index), || Ok::<_, ()>(Growing(100.into())))
                .await
                .expect("computes");
            values.push(lookup.into_parts().0);
        }
        assert_eq!(cache.snapshot().bytes, 400);
        values[3].0.store(250, Ordering::Relaxed);
        assert_eq!(cache.snapshot().bytes, 400, "not counted until reweighed");
        cache.reweigh(&key(3));
        assert_eq!(cache.snapshot().bytes, 550);
        cache.reweigh(&key(99));
        assert_eq!(cache.snapshot().bytes, 550, "no such key");
        // Grown past the limit: the least recently used go first.
        values[3].0.store(850, Ordering::Relaxed);
        cache.reweigh(&key(3));
        let snapshot = cache.snapshot();
        assert_eq!((snapshot.entries, snapshot.bytes), (2, 950), "{snapshot:?}");
        assert!(cache.contains(&key(3)) && cache.contains(&key(2)));
        assert!(!cache.contains(&key(0)) && !cache.contains(&key(1)));
        // Over the limit alone: nothing is held.
        values[3].0.store(1_001, Ordering::Relaxed);
        cache.reweigh(&key(3));
        let snapshot = cache.snapshot();
        assert_eq!((snapshot.entries, snapshot.bytes), (0, 0), "{snapshot:?}");
        assert_eq!(snapshot.evictions, 4);
    }

    #[tokio::test]
    async fn bytes_stay_within_the_byte_limit() {
        let cache = cache(1_000, 350);
        fill(&cache, 0..10, 100).await;
        let snapshot = cache.snapshot();
        assert_eq!((snapshot.entries, snapshot.bytes), (3, 300), "{snapshot:?}");
        assert_eq!(snapshot.evictions, 7, "{snapshot:?}");
        assert_eq!(snapshot.computations, 10);
    }

    #[tokio::test]
    async fn entries_stay_within_the_entry_limit() {
        let cache = cache(4, 1 << 40);
        fill(&cache, 0..12, 1).await;
        let snapshot = cache.snapshot();
        assert_eq!(snapshot.entries, 4, "{snapshot:?}");
        assert_eq!(snapshot.evictions, 8, "{snapshot:?}");
    }

    #[tokio::test]
    async fn a_value_heavier_than_the_byte_limit_is_not_held() {
        let cache = cache(10, 50);
        fill(&cache, 0..1, 51).await;
        let snapshot = cache.snapshot();
        assert_eq!(
            (snapshot.entries, snapshot.evictions),
            (0, 1),
            "{snapshot:?}"
        );
        assert!(cache.get(&key(0)).is_none());
    }

    /// Values 0 to 3 fill the cache; 0 is then used, so the next value evicts 1, the least
    /// recently used, where first-in-first-out would evict 0, the oldest.
    #[tokio::test]
    async fn a_full_cache_evicts_the_least_recently_used() {
        let cache = cache(4, 1 << 40);
        fill(&cache, 0..4, 1).await;
        assert!(cache.hit(&key(0)).is_some());
        fill(&cache, 4..5, 1).await;
        assert!(cache.get(&key(0)).is_some(), "the used value was evicted");
        assert!(
            cache.get(&key(1)).is_none(),
            "the least recently used was kept"
        );
        for index in 2..5 {
            assert!(cache.get(&key(index)).is_some(), "value {index}");
        }
    }

    #[tokio::test]
    async fn entries_expire_after_their_time_to_live() {
        let cache = ResultCache::new(CacheLimits {
            max_entries: 10,
            max_bytes: 1 << 30,
            time_to_live: Some(Duration::from_millis(50)),
        });
        fill(&cache, 0..1, 7).await;
        assert!(cache.get(&key(0)).is_some());
        tokio::time::sleep(Duration::from_millis(200)).await;
        assert!(cache.get(&key(0)).is_none());
        let snapshot = cache.snapshot();
        assert_eq!(
            (snapshot.entries, snapshot.bytes, snapshot.evictions),
            (0, 0, 1)
        );
    }

    #[tokio::test]
    async fn failures_are_not_cached() {
        let cache = cache(10, 1 << 30);
        let failed = cache
            .get_or_compute(key(0), || Err::<Weighing, _>("no"))
            .await;
        assert_eq!(failed.err(), Some("no"));
        let lookup = cache
            .get_or_compute(key(0), || Ok::<_, &str>(Weighing(1)))
            .await;
        assert!(matches!(lookup, Ok(Lookup::Miss(_))));
        assert_eq!(cache.snapshot().computations, 2);
    }

    /// Requests for a key being computed wait for that one computation and count as hits.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn concurrent_requests_compute_a_key_once() {
        let cache = Arc::new(cache(10, 1 << 30));
        let started = Arc::new(tokio::sync::Barrier::new(8));
        let requests: Vec<_> = (0..8)
            .map(|_| {
                let (cache, started) = (Arc::clone(&cache), Arc::clone(&started));
                tokio::spawn(async move {
                    started.wait().await;
                    cache
                        .get_or_compute(key(0), || {
                            std::thread::sleep(Duration::from_millis(20));
                            Ok::<_, ()>(Weighing(1))
                        })
                        .await
                        .expect("computes")
                        .into_parts()
                        .1
                })
            })
            .collect();
        let mut cached = 0;
        for request in requests {
            cached += usize::from(request.await.expect("joined"));
        }
        let snapshot = cache.snapshot();
        assert_eq!(snapshot.computations, 1, "{snapshot:?}");
        assert_eq!((cached, snapshot.hits, snapshot.misses), (7, 7, 1));
    }

    /// A fingerprint that every body shares.
    #[derive(Debug, Default)]
    struct Colliding;

    impl std::hash::Hasher for Colliding {
        fn finish(&self) -> u64 {
            0
        }

        fn write(&mut self, _bytes: &[u8]) {}
    }

    fn bodies<S: BuildHasher + Default>(max_entries: u64) -> ResultCache<Weighing, u32, S> {
        bodies_within::<S>(max_entries, 1 << 30)
    }

    fn bodies_within<S: BuildHasher + Default>(
        max_entries: u64,
        max_bytes: u64,
    ) -> ResultCache<Weighing, u32, S> {
        ResultCache::new(CacheLimits {
            max_entries,
            max_bytes,
            time_to_live: None,
        })
    }

    #[test]
    fn a_remembered_body_is_found_and_no_other() {
        let cache = bodies::<foldhash::quality::RandomState>(10);
        cache.remember_body(b"{\"mass\": 1}", 1);
        assert_eq!(cache.remembered_body(b"{\"mass\": 1}"), Some(1));
        assert_eq!(cache.remembered_body(b"{\"mass\": 2}"), None);
        assert_eq!(
            cache.remembered_body(b"{\"mass\":1}"),
            None,
            "byte for byte"
        );
    }

    /// Bodies that share a fingerprint are told apart by their bytes: neither is taken
    /// for the other, and the one remembered last holds the fingerprint.
    #[test]
    fn a_body_sharing_a_fingerprint_is_not_taken_for_the_remembered_one() {
        // Of one length: only their bytes tell them apart.
        let (first, second) = (b"first!", b"second");
        let cache = bodies::<std::hash::BuildHasherDefault<Colliding>>(10);
        cache.remember_body(first, 1);
        assert_eq!(cache.remembered_body(second), None);
        assert_eq!(cache.remembered_body(first), Some(1));
        cache.remember_body(second, 2);
        assert_eq!(cache.remembered_body(second), Some(2));
        assert_eq!(cache.remembered_body(first), None);
    }

    #[test]
    fn remembered_bodies_stay_within_the_entry_limit() {
        let cache = bodies::<foldhash::quality::RandomState>(3);
        for index in 0..4u32 {
            cache.remember_body(&index.to_le_bytes(), index);
        }
        assert_eq!(
            cache.remembered_body(&0u32.to_le_bytes()),
            None,
            "the oldest goes"
        );
        for index in 1..4u32 {
            assert_eq!(cache.remembered_body(&index.to_le_bytes()), Some(index));
        }
    }

    /// The remembered bodies' bytes stay within their share of the byte limit: the least
    /// recently used go first, one replaced under its fingerprint gives its bytes back, and
    /// one larger than the whole share is not remembered.
    #[test]
    fn remembered_bodies_stay_within_their_share_of_the_byte_limit() {
        let cache =
            bodies_within::<foldhash::quality::RandomState>(100, 100 * REMEMBERED_BODIES_SHARE);
        let body = |index: u8, length: usize| vec![index; length];
        for index in 0..4 {
            cache.remember_body(&body(index, 30), u32::from(index));
        }
        assert_eq!(cache.remembered_body(&body(0, 30)), None, "the oldest goes");
        for index in 1..4 {
            assert_eq!(
                cache.remembered_body(&body(index, 30)),
                Some(u32::from(index))
            );
        }
        assert_eq!(lock(&cache.bodies).bytes, 90);
        cache.remember_body(&body(1, 30), 10);
        assert_eq!(lock(&cache.bodies).bytes, 90, "replaced, not added");
        assert_eq!(lock(&cache.bodies).by_fingerprint.len(), 3);
        assert_eq!(cache.remembered_body(&body(1, 30)), Some(10));
        for index in 2..4 {
            assert_eq!(
                cache.remembered_body(&body(index, 30)),
                Some(u32::from(index))
            );
        }
        cache.remember_body(&body(9, 101), 9);
        assert_eq!(
            cache.remembered_body(&body(9, 101)),
            None,
            "larger than the share"
        );
        assert_eq!(lock(&cache.bodies).bytes, 90);
        cache.remember_body(&body(8, 100), 8);
        assert_eq!(
            cache.remembered_body(&body(8, 100)),
            Some(8),
            "the whole share"
        );
        assert_eq!(lock(&cache.bodies).bytes, 100);
        for index in 1..4 {
            assert_eq!(cache.remembered_body(&body(index, 30)), None);
        }
    }
}
