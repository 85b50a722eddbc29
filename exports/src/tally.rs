//! What passes from an export's rows to a file writer: the rows counted, and the first
//! refusal kept. A writer's source can only say "no more", so the refusal waits here to
//! be returned once the writer has stopped (and left no file).

use arrow_schema::ArrowError;
use release_views::ResearchError;

#[derive(Default)]
pub(crate) struct Tally {
    rows: u64,
    refused: Option<ResearchError>,
}

impl Tally {
    /// `next` as a writer takes it: counted by `rows` if it is rows, kept (and the end
    /// said) if it is a refusal.
    pub(crate) fn pass<T>(
        &mut self,
        next: Option<Result<T, ResearchError>>,
        rows: impl Fn(&T) -> usize,
    ) -> Option<Result<T, ArrowError>> {
        match next? {
            Ok(part) => {
                self.rows += rows(&part) as u64;
                Some(Ok(part))
            }
            Err(e) => {
                self.refused = Some(e);
                None
            }
        }
    }

    /// The rows written, or the refusal that stopped the writer.
    pub(crate) fn finish(self) -> Result<u64, ResearchError> {
        self.refused.map_or(Ok(self.rows), Err)
    }
}
