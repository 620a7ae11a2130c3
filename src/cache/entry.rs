//! What the service caches per flight condition: the computed report, and the JSON result
//! document that a writer given by the caller makes of it on first use.

use super::Weigh;
use bytes::Bytes;
use mixlogic_core::MixingReport;
use mixlogic_core::heap_size::HeapSize;
use std::sync::OnceLock;

/// One computed result.
#[derive(Debug)]
pub struct CachedResult {
    /// The computed report: the source of every representation.
    pub report: MixingReport,
    /// The JSON result document, written the first time a response needs it, since a batch
    /// point (or a text rendering) never does.
    document: OnceLock<Bytes>,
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
            report,
            document: OnceLock::new(),
        }
    }

    /// The JSON result document, written now by `write` (into a buffer of the estimated
    /// size) if this is its first use.
    pub fn document<E>(
        &self,
        write: impl FnOnce(&MixingReport, &mut Vec<u8>) -> Result<(), E>,
    ) -> Result<&Bytes, E> {
        if let Some(document) = self.document.get() {
            return Ok(document);
        }
        // A buffer of the estimated size is usually large enough: growing one by doubling
        // from empty copies the document several times over.
        let mut written = Vec::with_capacity(self.document_estimate());
        write(&self.report, &mut written)?;
        Ok(self.document.get_or_init(|| Bytes::from(written)))
    }

    /// The size of the JSON result document, estimated from the report's sizes, bytes.
    pub fn document_estimate(&self) -> usize {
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
}

/// The entry's own size, the report's heap and the document. The document may not be
/// written yet, and the weight must not change once the entry is in, so it counts by its
/// estimate (the capacity it is written into).
impl Weigh for CachedResult {
    fn weight_bytes(&self) -> u64 {
        let total =
            std::mem::size_of::<Self>() + self.report.heap_bytes() + self.document_estimate();
        total as u64
    }
}
