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

use super::documents::{BatchSummaryDocument, ContinuityReport, PointDocument};
use super::error::AppError;
use super::results::Results;
use crate::cache::{CachedResult, Lookup};
use crate::domain::trajectory::{Continuity, PointState, SummaryBuilder, continuity};
use crate::wire::batch::Batch;
use crate::wire::result::{DiagnosticsDocument, OutputDocument, rows_of};
use axum::body::Bytes;
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use http_body::{Body, Frame};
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

/// How a batch answer is framed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Framing {
    /// One JSON document `{"results": [...], "summary": {...}}`.
    Json,
    /// One JSON document per line: the points in order, then `{"summary": {...}}`.
    NdJson,
}

impl Framing {
    fn content_type(self) -> &'static str {
        match self {
            Framing::Json => "application/json",
            Framing::NdJson => "application/x-ndjson",
        }
    }
}

/// What a chunk hands back to the writer: its points, written, and what the summary needs.
struct ChunkOutcome {
    /// The points' documents, each followed by the framing's separator.
    written: Vec<u8>,
    /// Per point: its time, its state and its continuity with the point before.
    states: Vec<(f64, PointState, Continuity)>,
    cache_hits: usize,
    cache_misses: usize,
}

/// The answer to a checked batch: a streamed body in `framing`.
pub fn respond(results: Results, batch: Batch, framing: Framing) -> Response {
    let (sender, receiver) = mpsc::channel(chunks_in_flight());
    tokio::spawn(write_batch(results, Arc::new(batch), framing, sender));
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
    results: Results,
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
    let mut first_chunk = true;
    loop {
        while in_flight.len() < chunks_in_flight() && next < batch.len() {
            let range = next..(next + CHUNK_POINTS).min(batch.len());
            next = range.end;
            let (results, batch) = (results.clone(), Arc::clone(&batch));
            let handle = tokio::runtime::Handle::current();
            in_flight.push_back(tokio::task::spawn_blocking(move || {
                compute_chunk(&results, &batch, range, framing, &handle)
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
        let mut written = chunk.written;
        if framing == Framing::Json && !first_chunk {
            written.insert(0, b',');
        }
        first_chunk = false;
        if sender.send(Bytes::from(written)).await.is_err() {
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
    results: &Results,
    batch: &Batch,
    range: std::ops::Range<usize>,
    framing: Framing,
    handle: &tokio::runtime::Handle,
) -> ChunkOutcome {
    let mut outcome = ChunkOutcome {
        written: Vec::with_capacity(range.len() * 4096),
        states: Vec::with_capacity(range.len()),
        cache_hits: 0,
        cache_misses: 0,
    };
    let mut previous = range
        .start
        .checked_sub(1)
        .map(|before| point(results, batch, before, handle).1);
    for index in range {
        let (mut document, state, lookup) = point(results, batch, index, handle);
        match lookup {
            Some(true) => outcome.cache_hits += 1,
            Some(false) => outcome.cache_misses += 1,
            None => {}
        }
        let checks = previous
            .as_ref()
            .map(|before| continuity(before, &state, batch.dofs(), &batch.continuity))
            .unwrap_or_default();
        if index > 0 {
            let labels: Vec<String> = document
                .outputs
                .as_ref()
                .map(|outputs| outputs.iter().map(|o| o.label.clone()).collect())
                .unwrap_or_default();
            document.continuity = Some(ContinuityReport::new(&checks, &labels));
        }
        // The outputs are the same from point to point unless a patch changes the effectors:
        // they are written on the first point and wherever they change, not 24 times over.
        if previous.as_ref().and_then(PointState::outputs)
            == Some(state.outputs().unwrap_or_default())
            && state.outputs().is_some()
        {
            document.outputs = None;
        }
        if let Err(error) = serde_json::to_writer(&mut outcome.written, &document) {
            tracing::error!(%error, "cannot write a batch point");
        }
        outcome.written.push(match framing {
            Framing::Json => b',',
            Framing::NdJson => b'\n',
        });
        outcome.states.push((document.t, state.clone(), checks));
        previous = Some(state);
    }
    if framing == Framing::Json {
        outcome.written.pop();
    }
    outcome
}

/// The document and state of point `index`, and whether it came from the cache (`None`
/// when it was refused before reaching it).
fn point(
    results: &Results,
    batch: &Batch,
    index: usize,
    handle: &tokio::runtime::Handle,
) -> (PointDocument, PointState, Option<bool>) {
    let t = batch.time(index);
    let refused = |error: AppError, cache_key: Option<String>, state: PointState| {
        let document = PointDocument {
            t,
            cache_key,
            cached: None,
            dofs: None,
            outputs: None,
            matrix: None,
            diagnostics: None,
            warnings: None,
            continuity: None,
            error: Some(error.document()),
        };
        (document, state, None)
    };
    let problem = match batch.problem(index) {
        Ok(problem) => problem,
        Err(errors) => return refused(AppError::Invalid(errors), None, PointState::Invalid),
    };
    let (key, lookup) = match handle.block_on(results.lookup(&problem)) {
        Ok(found) => found,
        Err((key, error)) => {
            let state = match &error {
                AppError::RankDeficient(document) => PointState::RankDeficient {
                    rank: document.rank,
                },
                _ => PointState::Invalid,
            };
            return refused(error, Some(key.to_string()), state);
        }
    };
    let (result, cached): (Arc<CachedResult>, bool) = match lookup {
        Lookup::Hit(result) => (result, true),
        Lookup::Miss(result) => (result, false),
    };
    let mixing = &result.report.mixing;
    let document = PointDocument {
        t,
        cache_key: Some(key.to_string()),
        cached: Some(cached),
        dofs: Some(mixing.dofs().iter().map(|dof| dof.name()).collect()),
        outputs: Some(OutputDocument::all(
            mixing,
            result
                .report
                .reconfiguration
                .as_ref()
                .map(|reconfigured| &reconfigured.reconfiguration),
        )),
        matrix: Some(rows_of(&mixing.matrix)),
        diagnostics: Some(DiagnosticsDocument::new(mixing)),
        warnings: Some(result.report.warnings.clone()),
        continuity: None,
        error: None,
    };
    (document, PointState::of(mixing), Some(cached))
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
