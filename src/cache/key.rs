//! The cache key of a mixing problem: a BLAKE3 hash of the canonical encoding of the
//! *validated* problem ([`mixlogic_core::canonical`]), so that key order, white space, number
//! spelling, omitted defaults and the order of `dofs` never change the key, while any value
//! that changes the result does.
//!
//! The key depends on nothing but the problem and [`METHOD_VERSION`]: it is the same across
//! restarts, machines and replicas.

use mixlogic_core::MixingProblem;
use mixlogic_core::canonical;
use std::fmt;
use std::hash::{Hash, Hasher};
use std::str::FromStr;

/// The version of the method, of the result document and of its text renderings. Bump it
/// whenever the maths, the document or a rendering changes for the same problem, so that no
/// replica serves a result computed the old way under a new key's name, and no client's
/// `If-None-Match` keeps an old rendering (entity tags are made from the key).
pub const METHOD_VERSION: &str = "mixlogic effector-combination-logic v4";

/// Bytes the canonical encoding of a typical problem takes (a few engines and surfaces), so
/// that it is written into one allocation.
const ENCODING_CAPACITY: usize = 2048;

/// The hasher of the maps keyed by a [`CacheKey`] or by a body's fingerprint: foldhash's
/// fast one, seeded per map. Either key is a hash already, and hashing it reads one `u64`
/// (see `Hash for CacheKey`), which the standard library's SipHash took about 170
/// instructions over, four times per batch point (callgrind).
pub type KeyHasher = foldhash::fast::RandomState;

/// A 256-bit BLAKE3 digest, written as 64 lower-case hex digits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CacheKey(blake3::Hash);

impl CacheKey {
    /// The key of `problem`.
    ///
    /// The encoding is written whole and hashed at once: fed its hundreds of 8-byte pieces
    /// one by one, BLAKE3 takes more than twice the instructions.
    pub fn of(problem: &MixingProblem) -> Self {
        let mut encoding = Vec::with_capacity(ENCODING_CAPACITY);
        canonical::encode(METHOD_VERSION, problem, &mut encoding);
        Self(blake3::hash(&encoding))
    }

    /// The key that is the digest `bytes`.
    pub fn from_digest(bytes: [u8; 32]) -> Self {
        Self(blake3::Hash::from_bytes(bytes))
    }
}

impl CacheKey {
    /// The 64 lower-case hex digits of the digest, on the stack: a key written into a
    /// document costs no formatter.
    pub fn hex(&self) -> impl std::ops::Deref<Target = str> {
        self.0.to_hex()
    }
}

/// The 64 lower-case hex digits of the digest (BLAKE3's own encoding, without allocating).
impl fmt::Display for CacheKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.hex())
    }
}

/// Hashes the key's first 8 bytes: a digest is uniform already, so they spread keys as well
/// as all 32 would, and the cache hashes every key on each lookup, insertion and rebuild of
/// its tables.
impl Hash for CacheKey {
    fn hash<H: Hasher>(&self, state: &mut H) {
        state.write_u64(digest_prefix(self.0.as_bytes()));
    }
}

/// The first 8 bytes of a digest, little-endian.
fn digest_prefix(digest: &[u8; 32]) -> u64 {
    let [b0, b1, b2, b3, b4, b5, b6, b7, ..] = *digest;
    u64::from_le_bytes([b0, b1, b2, b3, b4, b5, b6, b7])
}

/// Why a string is not a cache key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NotACacheKey;

/// Parses 64 hex digits (either case), by BLAKE3's own decoder.
impl FromStr for CacheKey {
    type Err = NotACacheKey;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        blake3::Hash::from_hex(text)
            .map(Self)
            .map_err(|_| NotACacheKey)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::parse::parse_problem;
    use crate::wire::request::MixingRequest;

    fn key(json: &str) -> CacheKey {
        CacheKey::of(&parse_problem::<MixingRequest>(json.as_bytes()).expect("valid request"))
    }

    const BASE: &str = r#"{"dofs": ["roll", "pitch", "yaw"], "vehicle": {"title": "T", "mass": 100,
        "cg": [0, 0, 0], "inertia": {"ixx": 10, "iyy": 20, "izz": 30},
        "engines": [{"name": "E1", "thrust": 1000, "position": [-10, 1, 0],
                     "gimbal": {"kind": "double", "max_pitch_deg": 5, "max_yaw_deg": 5}},
                    {"name": "E2", "thrust": 1000, "position": [-10, -1, 0],
                     "gimbal": {"kind": "double", "max_pitch_deg": 5, "max_yaw_deg": 5}}]}}"#;

    #[test]
    fn key_order_and_white_space_do_not_matter() {
        let reordered = r#"{"vehicle":{"engines":[{"position":[-10,1,0],"thrust":1000,"name":"E1",
            "gimbal":{"max_yaw_deg":5,"max_pitch_deg":5,"kind":"double"}},{"gimbal":{"kind":
            "double","max_yaw_deg":5,"max_pitch_deg":5},"name":"E2","position":[-10,-1,0],
            "thrust":1000}],"inertia":{"izz":30,"iyy":20,"ixx":10},"cg":[0,0,0],"mass":100,
            "title":"T"},"dofs":["roll","pitch","yaw"]}"#;
        assert_eq!(key(BASE), key(reordered));
    }

    #[test]
    fn number_spelling_does_not_matter() {
        let spelt = BASE.replace(r#""mass": 100"#, r#""mass": 1.0e2"#);
        let decimal = BASE.replace(r#""mass": 100"#, r#""mass": 100.000"#);
        assert_eq!(key(BASE), key(&spelt));
        assert_eq!(key(BASE), key(&decimal));
        let one = BASE.replace(r#""max_pitch_deg": 5"#, r#""max_pitch_deg": 5e0"#);
        assert_eq!(key(BASE), key(&one));
    }

    #[test]
    fn omitted_defaults_equal_stated_defaults() {
        let stated = BASE
            .replace(
                r#"{"dofs""#,
                r#"{"name": "Kmix", "title": "Mixing Logic for T", "options": {"condition_warning": 1e6}, "demands": [], "dofs""#,
            )
            .replace(
                r#""izz": 30}"#,
                r#""izz": 30, "ixy": 0, "ixz": 0.0, "iyz": 0e0}"#,
            )
            .replace(
                r#""thrust": 1000,"#,
                r#""thrust": 1000, "elevation_deg": 0, "azimuth_deg": 0,"#,
            )
            .replace(r#""mass": 100"#, r#""mass": 100, "surfaces": []"#);
        assert_ne!(stated, BASE);
        assert_eq!(key(BASE), key(&stated));
    }

    #[test]
    fn negative_zero_equals_zero() {
        let negative = BASE.replace(r#""cg": [0, 0, 0]"#, r#""cg": [-0.0, 0, -0]"#);
        assert_eq!(key(BASE), key(&negative));
    }

    #[test]
    fn dof_order_does_not_matter_when_demands_follow_it() {
        let listed = BASE.replace(
            r#""dofs": ["roll", "pitch", "yaw"]"#,
            r#""dofs": ["roll", "pitch", "yaw"], "demands": [[0.1, 0.2, 0.3]]"#,
        );
        let shuffled = BASE.replace(
            r#""dofs": ["roll", "pitch", "yaw"]"#,
            r#""dofs": ["yaw", "roll", "pitch"], "demands": [[0.3, 0.1, 0.2]]"#,
        );
        assert_eq!(key(&listed), key(&shuffled));
    }

    #[test]
    fn every_real_change_changes_the_key() {
        let base = key(BASE);
        let changes = [
            (r#""thrust": 1000"#, r#""thrust": 1000.0000001"#),
            (r#""mass": 100"#, r#""mass": 101"#),
            (
                r#""dofs": ["roll", "pitch", "yaw"]"#,
                r#""dofs": ["roll", "pitch"]"#,
            ),
            (r#""kind": "double""#, r#""kind": "single""#),
            (r#""izz": 30}"#, r#""izz": 30, "ixy": 1}"#),
            (r#""name": "E1""#, r#""name": "E9""#),
            (
                r#"{"dofs""#,
                r#"{"options": {"rank_tolerance": 1e-9}, "dofs""#,
            ),
            (r#""thrust": 1000,"#, r#""thrust": 0,"#),
            (r#"{"dofs""#, r#"{"demands": [[0.1, 0, 0]], "dofs""#),
        ];
        for (from, to) in changes {
            let changed = BASE.replacen(from, to, 1);
            assert_ne!(changed, BASE, "{from} not found");
            assert_ne!(base, key(&changed), "{from} -> {to} kept the key");
        }
    }

    /// The key is the flight condition: the labels of the answer (its name and title, the
    /// vehicle's title) do not enter it.
    #[test]
    fn names_and_titles_do_not_change_the_key() {
        let base = key(BASE);
        for (from, to) in [
            (r#""title": "T""#, r#""title": "U""#),
            (r#"{"dofs""#, r#"{"name": "K2", "dofs""#),
            (r#"{"dofs""#, r#"{"title": "Another title", "dofs""#),
        ] {
            let relabelled = BASE.replacen(from, to, 1);
            assert_ne!(relabelled, BASE, "{from} not found");
            assert_eq!(base, key(&relabelled), "{from} -> {to} changed the key");
        }
    }

    #[test]
    fn a_moment_reference_changes_the_key() {
        let aero = r#""izz": 30},"#;
        let with = |reference: &str| {
            key(&BASE.replacen(
                aero,
                &format!(
                    r#""izz": 30}}, "aero": {{"dynamic_pressure": 1, "reference_area": 2, "chord": 3, "span": 4{reference}}},"#
                ),
                1,
            ))
        };
        let (without, at_origin, elsewhere) = (
            with(""),
            with(r#", "moment_reference": [0, 0, 0]"#),
            with(r#", "moment_reference": [1, 0, 0]"#),
        );
        assert_ne!(without, at_origin);
        assert_ne!(at_origin, elsewhere);
    }

    #[test]
    fn the_key_is_stable_across_releases() {
        // Replicas and restarts must agree on keys: this value changes only with the
        // encoding or METHOD_VERSION, and then on purpose.
        assert_eq!(
            key(BASE).to_string(),
            "b7cdd55da39b0bd091e1cb4d8a61ea3996d34da884bb2ff659a0d5fac86fe945"
        );
    }

    #[test]
    fn failures_and_weights_change_the_key_and_their_absence_does_not() {
        let base = key(BASE);
        let with = |members: &str| {
            key(&BASE.replacen(r#"{"dofs""#, &format!(r#"{{{members}, "dofs""#), 1))
        };
        // Nothing failed and every weight 1 is the plain request.
        assert_eq!(base, with(r#""failures": []"#));
        assert_eq!(
            base,
            with(r#""options": {"effector_weights": {}, "dof_weights": {}}"#)
        );
        assert_eq!(base, with(r#""options": {"effector_weights": {"E1": 1}}"#));
        let off = with(r#""failures": [{"effector": "E1", "mode": "off"}]"#);
        let other = with(r#""failures": [{"effector": "E2", "mode": "off"}]"#);
        let stuck = with(r#""failures": [{"effector": "E1", "mode": "stuck", "pitch_deg": 1}]"#);
        let held = with(r#""failures": [{"effector": "E1", "mode": "stuck"}]"#);
        let zero = with(r#""failures": [{"effector": "E1", "mode": "stuck", "pitch_deg": 0}]"#);
        let weighted = with(r#""options": {"effector_weights": {"E1": 2}}"#);
        let keys = [base, off, other, stuck, held, weighted];
        for (i, a) in keys.iter().enumerate() {
            for b in &keys[i + 1..] {
                assert_ne!(a, b);
            }
        }
        // An omitted stuck position is 0.
        assert_eq!(held, zero);
    }

    #[test]
    fn keys_round_trip_through_hex() {
        let original = key(BASE);
        let text = original.to_string();
        assert_eq!(text.len(), 64);
        assert!(
            text.bytes()
                .all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase())
        );
        assert_eq!(text.parse::<CacheKey>(), Ok(original));
        assert_eq!(text.to_uppercase().parse::<CacheKey>(), Ok(original));
        assert_eq!("abc".parse::<CacheKey>(), Err(NotACacheKey));
        assert_eq!("g".repeat(64).parse::<CacheKey>(), Err(NotACacheKey));
        assert_eq!("é".repeat(32).parse::<CacheKey>(), Err(NotACacheKey));
    }
}
