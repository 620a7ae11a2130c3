//! `POST /v1/mixing/batch`: a whole trajectory in one request, computed in parallel through
//! the flight-condition cache and streamed back in order.
//!
//! The points are cut into chunks of [`CHUNK_POINTS`]. Each chunk is computed on tokio's
//! blocking pool (never on an async worker), at most [`chunks_in_flight`] at a time, and
//! written to the response in order as soon as it and its predecessors are done, through a
//! channel of the same bound: memory stays bounded by the chunks in flight whatever the
//! batch size, and a client that reads slowly slows the computation down rather than
//! piling results up. Each chunk also recomputes (from the cache) the point just before it,
//! so that it can check the continuity of its first point on its own.

use super::error::AppError;
use super::extract::Framing;
use super::service::MixingService;
use crate::cache::{CacheKey, CachedResult};
use crate::wire::batch::Batch;
use crate::wire::response::batch::{BatchSummaryDocument, ContinuityReport, PointDocument};
use crate::wire::response::mixing::{DiagnosticsDocument, Displayed, OutputDocument, Rows};
use axum::body::Bytes;
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use http_body::{Body, Frame};
use mixlogic_core::mixing::MixingError;
use mixlogic_core::trajectory::{Continuity, PointState, SummaryBuilder, continuity};
use std::collections::VecDeque;
use std::convert::Infallible;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};
use tokio::sync::mpsc;

/// Points per unit of parallel work: large enough that a chunk's scheduling costs little
/// beside its computation (a point takes tens of microseconds), small enough that the first
/// lines of a stream leave early.
pub const CHUNK_POINTS: usize = 256;

/// Chunks computed or waiting to be written at once: two per core, so that every core has
/// work while the chunk at the head of the line is written.
pub fn chunks_in_flight() -> usize {
    2 * std::thread::available_parallelism().map_or(2, usize::from)
}

/// What a chunk hands back to the writer: its points, written, and what the summary needs.
struct ChunkOutcome {
    /// The points' documents, each with the framing's separator (JSON: a comma before
    /// every point but the batch's first; NDJSON: a newline after every point).
    written: Vec<u8>,
    /// Per point: its time, its state and its continuity with the point before.
    states: Vec<(f64, PointState, Continuity)>,
    cache_hits: usize,
    cache_misses: usize,
}

/// Bytes a chunk's buffer is first given per point: a `multi_boost_6dof` point (24 outputs,
/// 6 DOFs) takes about 4 kB, so that the buffer is seldom grown.
const POINT_BYTES: usize = 4608;

/// The answer to a checked batch: a streamed body in `framing`.
pub fn respond(service: MixingService, batch: Batch, framing: Framing) -> Response {
    let (sender, receiver) = mpsc::channel(chunks_in_flight());
    tokio::spawn(write_batch(service, Arc::new(batch), framing, sender));
    let mut response = ChannelBody { receiver }.into_response();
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
    if framing == Framing::Json
        && sender
            .send(Bytes::from_static(b"{\"results\":["))
            .await
            .is_err()
    {
        return;
    }
    let mut in_flight = VecDeque::new();
    let mut next = 0;
    loop {
        while in_flight.len() < chunks_in_flight() && next < batch.len() {
            let range = next..(next + CHUNK_POINTS).min(batch.len());
            next = range.end;
            let (service, batch) = (service.clone(), Arc::clone(&batch));
            let handle = tokio::runtime::Handle::current();
            in_flight.push_back(tokio::task::spawn_blocking(move || {
                compute_chunk(&service, &batch, range, framing, &handle)
            }));
        }
        let Some(job) = in_flight.pop_front() else {
            break;
        };
        let Ok(chunk) = job.await else {
            tracing::error!("a batch chunk panicked; the batch is cut short");
            return;
        };
        for (t, state, checks) in &chunk.states {
            summary.add(*t, state, checks);
        }
        hits += chunk.cache_hits;
        misses += chunk.cache_misses;
        if sender.send(Bytes::from(chunk.written)).await.is_err() {
            return;
        }
    }
    let summary = BatchSummaryDocument::new(&summary.finish(), hits, misses);
    let tail = match framing {
        Framing::Json => serde_json::to_vec(&summary)
            .map(|json| [b"],\"summary\":".as_slice(), &json, b"}"].concat()),
        Framing::NdJson => serde_json::to_vec(&SummaryLine { summary: &summary })
            .map(|json| [json.as_slice(), b"\n"].concat()),
    };
    match tail {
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

/// Computes the points of `range` (on a blocking thread) and writes their documents.
fn compute_chunk(
    service: &MixingService,
    batch: &Batch,
    range: std::ops::Range<usize>,
    framing: Framing,
    handle: &tokio::runtime::Handle,
) -> ChunkOutcome {
    let mut outcome = ChunkOutcome {
        written: Vec::with_capacity(range.len() * POINT_BYTES),
        states: Vec::with_capacity(range.len()),
        cache_hits: 0,
        cache_misses: 0,
    };
    let before_chunk = range
        .start
        .checked_sub(1)
        .map(|before| point(service, batch, before, handle).state);
    for index in range {
        let Point { t, found, state } = point(service, batch, index, handle);
        let previous = outcome
            .states
            .last()
            .map(|(_, state, _)| state)
            .or(before_chunk.as_ref());
        let checks = previous
            .map(|before| continuity(before, &state, batch.dofs(), &batch.continuity))
            .unwrap_or_default();
        // The outputs are the same from point to point unless a patch changes the effectors:
        // they are written on the first point and wherever they change, not 24 times over.
        let outputs_unchanged = previous
            .and_then(PointState::outputs)
            .is_some_and(|before| Some(before) == state.outputs());
        if framing == Framing::Json && index > 0 {
            outcome.written.push(b',');
        }
        let written = match &found {
            Ok(Found {
                key,
                result,
                cached,
            }) => {
                if *cached {
                    outcome.cache_hits += 1;
                } else {
                    outcome.cache_misses += 1;
                }
                let outputs = &result.report.mixing.effectiveness.outputs;
                let continuity = (index > 0).then(|| {
                    ContinuityReport::new(&checks, |i| {
                        outputs.get(i).map(|output| output.label().to_string())
                    })
                });
                let point = MixedPoint {
                    t,
                    key,
                    result,
                    cached: *cached,
                    outputs: !outputs_unchanged,
                    continuity: continuity.as_ref(),
                };
                point.write(&mut outcome.written)
            }
            Err(Refused { key, error }) => {
                let document = PointDocument {
                    t,
                    cache_key: key.as_ref().map(CacheKey::to_string),
                    cached: None,
                    dofs: None,
                    outputs: None,
                    matrix: None,
                    diagnostics: None,
                    warnings: None,
                    continuity: (index > 0).then(|| ContinuityReport::new(&checks, |_| None)),
                    error: Some(error.document()),
                };
                serde_json::to_writer(&mut outcome.written, &document)
            }
        };
        if let Err(error) = written {
            tracing::error!(%error, "cannot write a batch point");
        }
        if framing == Framing::NdJson {
            outcome.written.push(b'\n');
        }
        outcome.states.push((t, state, checks));
    }
    outcome
}

/// A point computed or fetched: its time, its result or why it has none, and its state.
struct Point {
    t: f64,
    found: Result<Found, Refused>,
    state: PointState,
}

/// A point's result: its key, the cache entry, and whether it came from the cache.
struct Found {
    key: CacheKey,
    result: Arc<CachedResult>,
    cached: bool,
}

/// Why a point has no result, with its key when it was keyed.
struct Refused {
    key: Option<CacheKey>,
    error: AppError,
}

/// Point `index` of `batch`, through the cache.
fn point(
    service: &MixingService,
    batch: &Batch,
    index: usize,
    handle: &tokio::runtime::Handle,
) -> Point {
    let t = batch.time(index);
    let problem = match batch.problem(index) {
        Ok(problem) => problem,
        Err(errors) => {
            return Point {
                t,
                found: Err(Refused {
                    key: None,
                    error: AppError::Invalid(errors),
                }),
                state: PointState::Invalid,
            };
        }
    };
    match handle.block_on(service.lookup(&problem)) {
        Ok((key, lookup)) => {
            let (result, cached) = lookup.into_parts();
            let state = PointState::of(&result.report.mixing);
            Point {
                t,
                found: Ok(Found {
                    key,
                    result,
                    cached,
                }),
                state,
            }
        }
        Err((key, error)) => {
            let state = match &error {
                MixingError::RankDeficient { report, .. } => {
                    PointState::RankDeficient { rank: report.rank }
                }
                MixingError::NoConvergence => PointState::Invalid,
            };
            Point {
                t,
                found: Err(Refused {
                    key: Some(key),
                    error: AppError::from(error),
                }),
                state,
            }
        }
    }
}

/// The document of a point with a matrix, written straight from its cache entry: the
/// members of a [`PointDocument`] in its order, without building one.
struct MixedPoint<'a> {
    t: f64,
    key: &'a CacheKey,
    result: &'a CachedResult,
    cached: bool,
    /// Whether `outputs` is written (the first point, or the effectors changed).
    outputs: bool,
    continuity: Option<&'a ContinuityReport>,
}

impl MixedPoint<'_> {
    /// Appends the document to `out`.
    fn write(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        use serde::ser::{SerializeMap, Serializer};
        let report = &self.result.report;
        let mixing = &report.mixing;
        let mut serializer = serde_json::Serializer::new(out);
        let mut map = serializer.serialize_map(None)?;
        map.serialize_entry("t", &self.t)?;
        map.serialize_entry("cache_key", &Displayed(self.key))?;
        map.serialize_entry("cached", &self.cached)?;
        let dofs: Vec<&str> = mixing.dofs().iter().map(|dof| dof.name()).collect();
        map.serialize_entry("dofs", &dofs)?;
        if self.outputs {
            let reconfiguration = report
                .reconfiguration
                .as_ref()
                .map(|reconfigured| &reconfigured.reconfiguration);
            map.serialize_entry("outputs", &OutputDocument::all(mixing, reconfiguration))?;
        }
        map.serialize_entry("matrix", &Rows(&mixing.matrix))?;
        map.serialize_entry("diagnostics", &DiagnosticsDocument::new(mixing))?;
        map.serialize_entry("warnings", &report.warnings)?;
        if let Some(continuity) = self.continuity {
            map.serialize_entry("continuity", continuity)?;
        }
        map.end()
    }
}

/// A response body fed by a channel, one frame per message, ending when the sender is
/// dropped.
struct ChannelBody {
    receiver: mpsc::Receiver<Bytes>,
}

impl Body for ChannelBody {
    type Data = Bytes;
    type Error = Infallible;

    fn poll_frame(
        self: Pin<&mut Self>,
        context: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, Infallible>>> {
        self.get_mut()
            .receiver
            .poll_recv(context)
            .map(|message| message.map(|bytes| Ok(Frame::data(bytes))))
    }
}

impl IntoResponse for ChannelBody {
    fn into_response(self) -> Response {
        Response::new(axum::body::Body::new(self))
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
    use crate::wire::response::mixing::{DiagnosticsDocument, OutputDocument, rows_of};
    use mixlogic_core::compute;
    use mixlogic_core::dof::Dof;
    use mixlogic_core::trajectory::{Continuity, ContinuityFlag};

    /// A point written straight from its entry is the serialized [`PointDocument`], byte for
    /// byte, with and without its outputs and continuity.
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
            let result = CachedResult::new(report);
            let mixing = &result.report.mixing;
            let labels: Vec<String> = mixing
                .effectiveness
                .outputs
                .iter()
                .map(|output| output.label().to_string())
                .collect();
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
            let continuity = ContinuityReport::new(&checks, |i| labels.get(i).cloned());
            for (outputs, continuity) in [(true, None), (false, Some(&continuity))] {
                let mut written = Vec::new();
                MixedPoint {
                    t: 1.5,
                    key: &key,
                    result: &result,
                    cached: outputs,
                    outputs,
                    continuity,
                }
                .write(&mut written)
                .expect("written");
                let document = PointDocument {
                    t: 1.5,
                    cache_key: Some(key.to_string()),
                    cached: Some(outputs),
                    dofs: Some(mixing.dofs().iter().map(|dof| dof.name()).collect()),
                    outputs: outputs.then(|| {
                        let reconfigured = result.report.reconfiguration.as_ref();
                        OutputDocument::all(mixing, reconfigured.map(|r| &r.reconfiguration))
                    }),
                    matrix: Some(rows_of(&mixing.matrix)),
                    diagnostics: Some(DiagnosticsDocument::new(mixing)),
                    warnings: Some(result.report.warnings.clone()),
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
