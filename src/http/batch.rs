//! `POST /v1/mixing/batch`: a whole trajectory in one request, computed in parallel through
//! the flight-condition cache and streamed back in order.
//!
//! The points are cut into chunks of [`CHUNK_POINTS`]. Each chunk is computed on tokio's
//! blocking pool (never on an async worker), at most [`chunks_computing`] at a time across
//! all batches, and written to the response in order as soon as it and its predecessors
//! are done. A batch keeps at most [`chunks_ahead`] chunks started and not yet written, and
//! sends them through a channel of [`chunks_computing`] places: memory stays bounded by the
//! chunks in flight whatever the batch size, and a client that reads slowly slows the
//! computation down rather than piling results up.
//!
//! A point's continuity is checked against the last point before it whose request was not
//! faulty (a point with a result, or a rank-deficient one with its rank): a faulty point
//! takes no part in the checks, so an engine that goes off, or a rank lost, across one is
//! still flagged. A chunk writes its points from its first such point on; those before it,
//! and it, depend on the chunks before, and are checked and written in order by the writer:
//! no point is looked up twice, so no lookup changes another's accounting.
//!
//! A point is `cached` when its result was in the cache before this batch first asked for
//! its flight condition; a batch of distinct points on a cold cache has no hit.

use super::error::AppError;
use super::extract::Framing;
use super::service::MixingService;
use crate::cache::{CacheKey, CachedResult, KeyHasher};
use crate::wire::batch::Batch;
use crate::wire::response::batch::{BatchSummaryDocument, ContinuityReport, PointDocument};
use crate::wire::response::fields::{Fields, PointMember};
use crate::wire::response::mixing::{DiagnosticsDocument, MixingDocument, OutputDocument, Rows};
use axum::body::{Body, Bytes};
use axum::http::{HeaderValue, header};
use axum::response::Response;
use mixlogic_core::dof::DofSet;
use mixlogic_core::effectiveness::Output;
use mixlogic_core::mixing::MixingError;
use mixlogic_core::trajectory::{Continuity, PointState, SummaryBuilder, continuity};
use std::collections::{HashMap, VecDeque};
use std::convert::Infallible;
use std::fmt::Write as _;
use std::sync::{Arc, LazyLock, Mutex, PoisonError};
use tokio::sync::{Semaphore, mpsc};
use tokio_stream::StreamExt;
use tokio_stream::wrappers::ReceiverStream;

/// Points per unit of parallel work: large enough that a chunk's scheduling costs little
/// beside its computation (a point takes tens of microseconds), small enough that the first
/// lines of a stream leave early.
pub const CHUNK_POINTS: usize = 256;

/// Chunks computed at once across all batches: two per core, so that every core has work
/// while a chunk's thread waits (on a page fault, on the cache's lock), and so that
/// concurrent batches share the cores (and the blocking threads, each with its own
/// allocator pages) instead of adding theirs. One per core computed batches 4 to 8 % slower
/// (`bench/batch_pairs.py`). Read once: the standard library asks the operating system (and
/// its cgroup files) each time.
pub fn chunks_computing() -> usize {
    static CHUNKS_COMPUTING: LazyLock<usize> =
        LazyLock::new(|| 2 * std::thread::available_parallelism().map_or(2, usize::from));
    *CHUNKS_COMPUTING
}

/// Chunks a batch keeps started and not yet written: twice [`chunks_computing`], so that the
/// cores go on with the chunks after it while the chunk at the head of the line, which must
/// be written first, is still being computed. With as many as are computed, a core idled
/// whenever the head chunk finished last, and batches took 2 to 6 % longer
/// (`bench/batch_pairs.py`).
pub fn chunks_ahead() -> usize {
    2 * chunks_computing()
}

/// The permits of [`chunks_computing`], which every batch's chunks share.
static COMPUTING: LazyLock<Arc<Semaphore>> =
    LazyLock::new(|| Arc::new(Semaphore::new(chunks_computing())));

/// Bytes the buffer of a chunk's first point is given: a `multi_boost_6dof` point (24
/// outputs, 6 DOFs) takes about 4 kB.
const POINT_BYTES: usize = 4608;

/// For each flight condition this batch asked for, whether its result was in the cache
/// before the batch first asked: the one answer of `cached` for every point of it.
type Asked = Mutex<HashMap<CacheKey, bool, KeyHasher>>;

/// What a chunk hands back to the writer.
struct ChunkOutcome {
    /// Its points up to and including the first that was not faulty (all of them when
    /// every one was), computed but not written: their continuity depends on the chunks
    /// before.
    head: Vec<Point>,
    /// The other points' documents, each with the framing's separator (JSON: a comma
    /// before the point; NDJSON and CSV: a line break after it).
    written: Vec<u8>,
    /// The summary of the points after the head (their states, and their continuity with
    /// the point they are checked against), summed up on the chunk's thread.
    summary: SummaryBuilder,
    /// The chunk's last point that was not faulty, when that is not in the head.
    last_known: Option<Point>,
    cache_hits: usize,
    cache_misses: usize,
}

/// Whether later points' continuity is checked against `point`: its request was not faulty
/// (it has a result, or a rank).
fn known(point: &Point) -> bool {
    !matches!(point.state, PointState::Invalid)
}

/// The answer to a checked batch: a streamed body in `framing`.
pub fn respond(service: MixingService, batch: Batch, framing: Framing) -> Response {
    let (sender, receiver) = mpsc::channel(chunks_computing());
    tokio::spawn(write_batch(service, Arc::new(batch), framing, sender));
    let stream = ReceiverStream::new(receiver).map(Ok::<Bytes, Infallible>);
    let mut response = Response::new(Body::from_stream(stream));
    response.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static(framing.content_type()),
    );
    response
}

/// Computes the chunks in order, a bounded number at a time, and sends each as it is done.
/// Stops early when the client has gone.
async fn write_batch(
    service: MixingService,
    batch: Arc<Batch>,
    framing: Framing,
    sender: mpsc::Sender<Bytes>,
) {
    let dofs = batch.dofs();
    let mut summary = SummaryBuilder::new(dofs);
    let (mut hits, mut misses) = (0, 0);
    let asked: Arc<Asked> = Arc::default();
    let opening = match framing {
        Framing::Json(_) => Some(Bytes::from_static(b"{\"results\":[")),
        Framing::NdJson(_) => None,
        Framing::Csv => Some(Bytes::from(csv_header(dofs))),
    };
    if let Some(opening) = opening
        && sender.send(opening).await.is_err()
    {
        return;
    }
    let mut in_flight = VecDeque::new();
    let mut next = 0;
    let mut last_known: Option<Point> = None;
    loop {
        while in_flight.len() < chunks_ahead() && next < batch.len() {
            let range = next..(next + CHUNK_POINTS).min(batch.len());
            next = range.end;
            let (service, batch, asked) = (service.clone(), Arc::clone(&batch), Arc::clone(&asked));
            let handle = tokio::runtime::Handle::current();
            let computing = Arc::clone(&COMPUTING);
            in_flight.push_back(tokio::spawn(async move {
                // The semaphore is never closed.
                let _permit = computing.acquire_owned().await.ok();
                tokio::task::spawn_blocking(move || {
                    compute_chunk(&service, &batch, &asked, range, framing, &handle)
                })
                .await
            }));
        }
        let Some(job) = in_flight.pop_front() else {
            break;
        };
        let Ok(Ok(chunk)) = job.await else {
            tracing::error!("a batch chunk panicked; the batch is cut short");
            return;
        };
        let ChunkOutcome {
            head: head_points,
            written,
            summary: others,
            last_known: chunk_last_known,
            cache_hits,
            cache_misses,
        } = chunk;
        // Usually one point: the head is longer only after points whose requests are faulty,
        // whose documents are short.
        let mut head = Vec::with_capacity(POINT_BYTES);
        for point in head_points {
            let checks = last_known
                .as_ref()
                .map(|before| continuity(&before.state, &point.state, dofs, &batch.continuity))
                .unwrap_or_default();
            write_point(
                &mut head,
                framing,
                dofs,
                &point,
                last_known.as_ref(),
                &checks,
            );
            summary.add(point.t, &point.state, &checks);
            hits += point.cached.map_or(0, usize::from);
            misses += point.cached.map_or(0, |cached| usize::from(!cached));
            if known(&point) {
                last_known = Some(point);
            }
        }
        summary.append(others);
        hits += cache_hits;
        misses += cache_misses;
        if chunk_last_known.is_some() {
            last_known = chunk_last_known;
        }
        if sender.send(Bytes::from(head)).await.is_err()
            || sender.send(Bytes::from(written)).await.is_err()
        {
            return;
        }
    }
    let summary = BatchSummaryDocument::new(&summary.finish(), hits, misses);
    let tail = match framing {
        Framing::Json(_) => serde_json::to_vec(&summary)
            .map(|json| [b"],\"summary\":".as_slice(), &json, b"}"].concat()),
        Framing::NdJson(_) => serde_json::to_vec(&SummaryLine { summary: &summary })
            .map(|json| [json.as_slice(), b"\n"].concat()),
        Framing::Csv => Ok(Vec::new()),
    };
    match tail {
        Ok(tail) if tail.is_empty() => {}
        Ok(tail) => {
            let _ = sender.send(Bytes::from(tail)).await;
        }
        Err(error) => tracing::error!(%error, "cannot write a batch summary"),
    }
}

/// The last line of an NDJSON batch.
#[derive(serde::Serialize)]
struct SummaryLine<'a> {
    summary: &'a BatchSummaryDocument,
}

/// Computes the points of `range` (on a blocking thread) and writes those after its head
/// (see [`ChunkOutcome::head`]).
fn compute_chunk(
    service: &MixingService,
    batch: &Batch,
    asked: &Asked,
    range: std::ops::Range<usize>,
    framing: Framing,
    handle: &tokio::runtime::Handle,
) -> ChunkOutcome {
    let mut head = Vec::new();
    let mut indices = range.clone();
    let mut outputs = None;
    for index in indices.by_ref() {
        let point = point(service, batch, asked, index, handle, &mut outputs);
        let done = known(&point);
        head.push(point);
        if done {
            break;
        }
    }
    let mut written = Vec::new();
    let dofs = batch.dofs();
    let mut summary = SummaryBuilder::new(dofs);
    let mut last_known: Option<Point> = None;
    let (mut cache_hits, mut cache_misses) = (0, 0);
    let mut first_written = true;
    for index in indices {
        let point = point(service, batch, asked, index, handle, &mut outputs);
        // Points follow the head only when it ends at a point that was not faulty.
        let before = last_known.as_ref().or(head.last());
        let checks = before
            .map(|before| continuity(&before.state, &point.state, dofs, &batch.continuity))
            .unwrap_or_default();
        write_point(&mut written, framing, dofs, &point, before, &checks);
        if first_written {
            // The chunk's other points take about as much as this one: one buffer of that
            // size, rather than a guess that is too small (and grows by copying) or too
            // large.
            written.reserve(written.len() * (range.end - index));
            first_written = false;
        }
        match point.cached {
            Some(true) => cache_hits += 1,
            Some(false) => cache_misses += 1,
            None => {}
        }
        summary.add(point.t, &point.state, &checks);
        if known(&point) {
            last_known = Some(point);
        }
    }
    ChunkOutcome {
        head,
        written,
        summary,
        last_known,
        cache_hits,
        cache_misses,
    }
}

/// A point computed or fetched: its place, time, result or why it has none, state, and
/// whether it counts as a hit (`None` for a point without a result).
struct Point {
    index: usize,
    t: f64,
    found: Result<Found, Refused>,
    state: PointState,
    cached: Option<bool>,
}

/// A point's result: its key and the cache entry.
struct Found {
    key: CacheKey,
    result: Arc<CachedResult>,
}

/// Why a point has no result, with its key when it was keyed.
struct Refused {
    key: Option<CacheKey>,
    error: AppError,
}

/// Point `index` of `batch`, through the cache. `outputs` are the outputs of the chunk's
/// last point with a result, which a result computed now shares when it has the same, and
/// which become its own.
fn point(
    service: &MixingService,
    batch: &Batch,
    asked: &Asked,
    index: usize,
    handle: &tokio::runtime::Handle,
    outputs: &mut Option<Arc<[Output]>>,
) -> Point {
    let t = batch.time(index);
    let problem = match batch.problem(index) {
        Ok(problem) => problem,
        Err(errors) => {
            return Point {
                index,
                t,
                found: Err(Refused {
                    key: None,
                    error: AppError::Invalid(errors),
                }),
                state: PointState::Invalid,
                cached: None,
            };
        }
    };
    let key = CacheKey::of(&problem);
    let cached_before = *asked
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .entry(key)
        .or_insert_with(|| service.is_cached(&key));
    match handle.block_on(service.lookup(key, &problem, outputs.as_ref())) {
        Ok(lookup) => {
            let (result, _) = lookup.into_parts();
            *outputs = Some(Arc::clone(&result.report.mixing.effectiveness.outputs));
            let state = PointState::of(&result.report);
            Point {
                index,
                t,
                found: Ok(Found { key, result }),
                state,
                cached: Some(cached_before),
            }
        }
        Err(error) => {
            let state = match &error {
                MixingError::RankDeficient { report, .. } => {
                    PointState::RankDeficient { rank: report.rank }
                }
                MixingError::NoConvergence => {
                    // A bug, as on a single request, where the error response logs it.
                    tracing::error!(index, %error, "a batch point could not be computed");
                    PointState::Invalid
                }
            };
            Point {
                index,
                t,
                found: Err(Refused {
                    key: Some(key),
                    error: AppError::from(error),
                }),
                state,
                cached: None,
            }
        }
    }
}

/// Appends `point` to `out` in `framing`, with its continuity `checks` with the point
/// `before` (none for the batch's first point).
fn write_point(
    out: &mut Vec<u8>,
    framing: Framing,
    dofs: DofSet,
    point: &Point,
    before: Option<&Point>,
    checks: &Continuity,
) {
    if let Framing::Csv = framing {
        write_csv_rows(out, dofs, point);
        return;
    }
    let fields = framing.fields();
    if matches!(framing, Framing::Json(_)) && point.index > 0 {
        out.push(b',');
    }
    let continuity =
        (point.index > 0 && fields.contains(PointMember::Continuity)).then_some(checks);
    let written = match &point.found {
        Ok(Found { key, result }) => {
            let outputs = &result.report.mixing.effectiveness.outputs;
            // The outputs are the same from point to point unless a patch changes the
            // effectors or their limits, an engine goes off or on, or the point's failures
            // differ: they are written on the first point and wherever they change, not at
            // every point.
            let outputs_unchanged = before
                .and_then(|before| before.found.as_ref().ok())
                .is_some_and(|known| {
                    OutputDocument::same_for(&known.result.report, &result.report)
                });
            let continuity = continuity.map(|checks| ContinuityReport::new(checks, outputs));
            MixedPoint {
                t: point.t,
                key,
                result,
                cached: point.cached.unwrap_or(false),
                outputs: !outputs_unchanged,
                continuity: continuity.as_ref(),
                fields,
            }
            .write(out)
        }
        Err(Refused { key, error }) => {
            let document = PointDocument {
                t: point.t,
                cache_key: key.as_ref().map(CacheKey::to_string),
                cached: None,
                dofs: None,
                outputs: None,
                matrix: None,
                diagnostics: None,
                warnings: None,
                reconfiguration: None,
                continuity: continuity.map(|checks| ContinuityReport::new(checks, &[])),
                error: Some(error.document()),
            };
            serde_json::to_writer(&mut *out, &document)
        }
    };
    if let Err(error) = written {
        tracing::error!(%error, "cannot write a batch point");
    }
    if let Framing::NdJson(_) = framing {
        out.push(b'\n');
    }
}

/// The CSV header: `t,output,status,<dofs>,error`.
fn csv_header(dofs: DofSet) -> Vec<u8> {
    let mut header = String::from("t,output,status");
    for dof in dofs.iter() {
        header.push(',');
        header.push_str(dof.name());
    }
    header.push_str(",error\n");
    header.into_bytes()
}

/// The CSV rows of `point`: one per output (`t`, the output's label, its status —
/// `active`, `failed` or `off`, as in the single CSV — its gains, an empty error), or one
/// for a refused point (`t`, no output, status or gains, the problem in words). Numbers are
/// written in their shortest round-trip form.
fn write_csv_rows(out: &mut Vec<u8>, dofs: DofSet, point: &Point) {
    let mut text = String::new();
    let t = point.t;
    match &point.found {
        Ok(Found { result, .. }) => {
            let mixing = &result.report.mixing;
            let mut label = String::new();
            for (i, output) in mixing.effectiveness.outputs.iter().enumerate() {
                label.clear();
                let _ = write!(label, "{}", output.label());
                let status = result.report.output_status(i).name();
                let _ = write!(text, "{t:?},{},{status}", csv_field(&label));
                for j in 0..mixing.matrix.ncols() {
                    let _ = write!(text, ",{:?}", mixing.matrix[(i, j)]);
                }
                text.push_str(",\n");
            }
        }
        Err(Refused { error, .. }) => {
            let _ = write!(text, "{t:?},,");
            for _ in dofs.iter() {
                text.push(',');
            }
            text.push(',');
            text.push_str(&csv_field(&refusal(error)));
            text.push('\n');
        }
    }
    out.extend_from_slice(text.as_bytes());
}

/// A refusal in one line: status, title, detail and each fault at its pointer.
fn refusal(error: &AppError) -> String {
    let document = error.document();
    let problem = document.problem();
    let mut text = format!("{} {}: {}", problem.status, problem.title, problem.detail);
    for fault in &problem.errors {
        let _ = write!(text, "; {}: {}", fault.pointer, fault.message);
    }
    text
}

/// Quotes a CSV field when it holds a comma, quote or line break (RFC 4180).
fn csv_field(text: &str) -> std::borrow::Cow<'_, str> {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\"")).into()
    } else {
        text.into()
    }
}

/// The document of a point with a matrix, written straight from its cache entry: the
/// members of a [`PointDocument`] in its order that `fields` selects, without building one.
struct MixedPoint<'a> {
    t: f64,
    key: &'a CacheKey,
    result: &'a CachedResult,
    cached: bool,
    /// Whether `outputs` is written (the first point, or they differ from the point
    /// before's).
    outputs: bool,
    continuity: Option<&'a ContinuityReport>,
    fields: Fields<PointMember>,
}

impl MixedPoint<'_> {
    /// Appends the document to `out`.
    fn write(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        use serde::ser::{SerializeMap, Serializer};
        let report = &self.result.report;
        let mixing = &report.mixing;
        let fields = self.fields;
        let mut serializer = serde_json::Serializer::new(out);
        let mut map = serializer.serialize_map(None)?;
        map.serialize_entry("t", &self.t)?;
        map.serialize_entry("cache_key", &*self.key.hex())?;
        if fields.contains(PointMember::Cached) {
            map.serialize_entry("cached", &self.cached)?;
        }
        if fields.contains(PointMember::Dofs) {
            let dofs: Vec<&str> = mixing.dofs().iter().map(|dof| dof.name()).collect();
            map.serialize_entry("dofs", &dofs)?;
        }
        if self.outputs && fields.contains(PointMember::Outputs) {
            let reconfiguration = report
                .reconfiguration
                .as_ref()
                .map(|reconfigured| &reconfigured.reconfiguration);
            let outputs = OutputDocument::all(mixing, reconfiguration, &report.off);
            map.serialize_entry("outputs", &outputs)?;
        }
        if fields.contains(PointMember::Matrix) {
            map.serialize_entry("matrix", &Rows(&mixing.matrix))?;
        }
        if fields.contains(PointMember::Diagnostics) {
            map.serialize_entry("diagnostics", &DiagnosticsDocument::new(mixing))?;
        }
        if fields.contains(PointMember::Warnings) {
            map.serialize_entry("warnings", &report.warnings)?;
        }
        if fields.contains(PointMember::Reconfiguration)
            && let Some(reconfiguration) = MixingDocument::reconfiguration_of(report)
        {
            map.serialize_entry("reconfiguration", &reconfiguration)?;
        }
        if let Some(continuity) = self.continuity {
            map.serialize_entry("continuity", continuity)?;
        }
        map.end()
    }
}

#[cfg(test)]
mod tests {
    use super::{MixedPoint, PointDocument};
    use crate::cache::{CacheKey, CachedResult};
    use crate::http::examples::REQUEST_EXAMPLES;
    use crate::wire::parse::parse_problem;
    use crate::wire::request::MixingRequest;
    use crate::wire::response::batch::ContinuityReport;
    use crate::wire::response::fields::{Fields, PointMember};
    use crate::wire::response::mixing::{
        DiagnosticsDocument, MixingDocument, OutputDocument, rows_of,
    };
    use mixlogic_core::compute;
    use mixlogic_core::dof::Dof;
    use mixlogic_core::format::Heading;
    use mixlogic_core::trajectory::{Continuity, ContinuityFlag};

    /// A point written straight from its entry is the serialized [`PointDocument`], byte for
    /// byte, with and without its outputs and continuity, whole or as a selection.
    #[test]
    fn a_written_point_is_its_point_document() {
        let with_a_failure = REQUEST_EXAMPLES.iter().map(|(name, request)| {
            let mut request: serde_json::Value = serde_json::from_str(request).expect(name);
            let effector = request["vehicle"]["engines"][0]["name"].clone();
            request["failures"] = serde_json::json!([{"effector": effector, "mode": "off"}]);
            (*name, request.to_string())
        });
        let requests = REQUEST_EXAMPLES
            .iter()
            .map(|(name, request)| (*name, request.to_string()))
            .chain(with_a_failure);
        for (name, request) in requests {
            let problem = parse_problem::<MixingRequest>(request.as_bytes()).expect(name);
            let key = CacheKey::of(&problem);
            let Ok(report) = compute(&problem) else {
                continue;
            };
            let result = CachedResult::new(report, Heading::of(&problem));
            let mixing = &result.report.mixing;
            let checks = Continuity {
                relative_change: Some(0.5),
                flags: vec![
                    ContinuityFlag::Jump {
                        relative_change: 0.5,
                    },
                    ContinuityFlag::OutputJump {
                        output: 1,
                        relative_change: 0.7,
                    },
                    ContinuityFlag::SignChange {
                        output: 0,
                        dof: Dof::Roll,
                        before: 1.0,
                        after: -1.0,
                    },
                ],
            };
            let continuity = ContinuityReport::new(&checks, &mixing.effectiveness.outputs);
            let selection = Fields::<PointMember>::parse("matrix,cached").expect("members");
            for (outputs, continuity, fields) in [
                (true, None, Fields::all()),
                (false, Some(&continuity), Fields::all()),
                (true, Some(&continuity), selection),
            ] {
                let mut written = Vec::new();
                MixedPoint {
                    t: 1.5,
                    key: &key,
                    result: &result,
                    cached: outputs,
                    outputs,
                    continuity,
                    fields,
                }
                .write(&mut written)
                .expect("written");
                let selected = |member| fields.contains(member);
                let document = PointDocument {
                    t: 1.5,
                    cache_key: Some(key.to_string()),
                    cached: selected(PointMember::Cached).then_some(outputs),
                    dofs: selected(PointMember::Dofs)
                        .then(|| mixing.dofs().iter().map(|dof| dof.name()).collect()),
                    outputs: (outputs && selected(PointMember::Outputs)).then(|| {
                        let reconfigured = result.report.reconfiguration.as_ref();
                        OutputDocument::all(
                            mixing,
                            reconfigured.map(|r| &r.reconfiguration),
                            &result.report.off,
                        )
                    }),
                    matrix: Some(rows_of(&mixing.matrix)),
                    diagnostics: selected(PointMember::Diagnostics)
                        .then(|| DiagnosticsDocument::new(mixing)),
                    warnings: selected(PointMember::Warnings)
                        .then(|| result.report.warnings.clone()),
                    reconfiguration: selected(PointMember::Reconfiguration)
                        .then(|| MixingDocument::reconfiguration_of(&result.report))
                        .flatten(),
                    continuity: continuity.cloned(),
                    error: None,
                };
                let expected = serde_json::to_vec(&document).expect("serialized");
                assert_eq!(
                    String::from_utf8(written).expect("UTF-8"),
                    String::from_utf8(expected).expect("UTF-8"),
                    "{name}"
                );
            }
        }
    }
}
