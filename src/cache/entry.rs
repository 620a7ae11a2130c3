//! What the service caches per flight condition: the computed report, the heading of the
//! request that computed it, and the members of the JSON result document that a writer
//! given by the caller makes of it on first use.

use super::Weigh;
use crate::wire::response::fields::{Fields, Members as _, ResultMember};
use crate::wire::response::writer::Span;
use bytes::Bytes;
use mixlogic_core::MixingReport;
use mixlogic_core::format::Heading;
use mixlogic_core::heap_size::HeapSize;
use std::sync::OnceLock;

/// One computed result.
#[derive(Debug)]
pub struct CachedResult {
    /// The computed report: the source of every representation.
    pub report: MixingReport,
    /// The name and title of the request that computed it: those of an answer to
    /// `GET /v1/mixing/{cache_key}`, which names no heading of its own. Every other answer
    /// carries its own request's.
    pub heading: Heading,
    /// The members of the JSON result document that depend on the flight condition alone,
    /// written the first time a response needs them, since a batch point (or a text
    /// rendering) never does.
    document: OnceLock<Members>,
}

/// The written members of a result document: comma-separated `"name":value` members, and
/// where each lies, so that an answer can carry any selection of them without copying.
#[derive(Debug)]
pub struct Members {
    pub bytes: Bytes,
    pub spans: Vec<Span>,
    /// The bytes of the buffers they were written into, as allocated.
    allocated_bytes: usize,
}

/// Bytes a serialized number takes in a result document, about (shortest round-trip form
/// and a separator).
const DOCUMENT_BYTES_PER_NUMBER: usize = 22;
/// Bytes an output takes in a result document's `outputs`, about.
const DOCUMENT_BYTES_PER_OUTPUT: usize = 160;
/// Bytes of a result document beyond its matrices and outputs, about.
const DOCUMENT_BYTES_OTHER: usize = 1536;
/// The members of a result document, at most.
const SPANS: usize = 12;

impl CachedResult {
    /// The entry of `report`, computed for a request headed `heading`; its document is
    /// written on first use.
    pub fn new(report: MixingReport, heading: Heading) -> Self {
        Self {
            report,
            heading,
            document: OnceLock::new(),
        }
    }

    /// The document's members, written now by `write` (into a buffer of the estimated size,
    /// with their spans) if this is their first use.
    pub fn document<E>(
        &self,
        write: impl FnOnce(&MixingReport, &mut Vec<u8>, &mut Vec<Span>) -> Result<(), E>,
    ) -> Result<&Members, E> {
        if let Some(document) = self.document.get() {
            return Ok(document);
        }
        // A buffer of the estimated size is usually large enough: growing one by doubling
        // from empty copies the document several times over.
        let mut written = Vec::with_capacity(self.document_estimate());
        let mut spans = Vec::with_capacity(SPANS);
        write(&self.report, &mut written, &mut spans)?;
        let allocated_bytes = written.capacity() + spans.capacity() * std::mem::size_of::<Span>();
        Ok(self.document.get_or_init(|| Members {
            bytes: Bytes::from(written),
            spans,
            allocated_bytes,
        }))
    }

    /// The document's members if they are written already.
    pub fn written(&self) -> Option<&Members> {
        self.document.get()
    }

    /// The size of the JSON result document, estimated from the report's sizes, bytes.
    pub fn document_estimate(&self) -> usize {
        self.selection_estimate(Fields::all())
    }

    /// The size of the members `fields` selects, estimated from the report's sizes, bytes:
    /// the matrices and outputs by their sizes, anything else by a share of the rest.
    pub fn selection_estimate(&self, fields: Fields<ResultMember>) -> usize {
        let mixing = &self.report.mixing;
        let numbers = [
            (ResultMember::Matrix, &mixing.matrix),
            (ResultMember::NormalizedMatrix, &mixing.normalized),
            (ResultMember::Effectiveness, &mixing.effectiveness.matrix),
        ]
        .iter()
        .filter(|(member, _)| fields.contains(*member))
        .map(|(_, matrix)| matrix.nrows() * matrix.ncols())
        .sum::<usize>();
        let outputs = if fields.contains(ResultMember::Outputs) {
            mixing.effectiveness.outputs.len() * DOCUMENT_BYTES_PER_OUTPUT
        } else {
            0
        };
        let others = ResultMember::ALL
            .iter()
            .filter(|member| fields.contains(**member))
            .count();
        numbers * DOCUMENT_BYTES_PER_NUMBER
            + outputs
            + DOCUMENT_BYTES_OTHER * others / ResultMember::ALL.len()
    }
}

/// The entry's own size, the report's heap and, once written, the document. An entry whose
/// document is never written (a batch point's, a `?fields=` selection's) weighs what it
/// holds: for `multi_boost_6dof` about 7 kB, not the 22 kB it would with the document. So
/// the weight grows when the document is written: the service then reweighs the entry
/// ([`super::ResultCache::reweigh`]).
impl Weigh for CachedResult {
    fn weight_bytes(&self) -> u64 {
        let total = std::mem::size_of::<Self>()
            + self.report.heap_bytes()
            + self.heading.name.len()
            + self.heading.title.len()
            + self.written().map_or(0, |members| members.allocated_bytes);
        total as u64
    }
}
