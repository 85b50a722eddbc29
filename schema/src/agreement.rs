//! What agreement.parquet and marker_qc.parquet record as words: the scope a kappa is
//! computed over, and a finding's severity. Written and read back through these types
//! only, so a writer and a reader cannot disagree on the spelling.

use serde::Serialize;

/// The scores a Cohen's kappa is computed over: all items, one instrument's, one
/// participant's, or one item's.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(tag = "scope", content = "id", rename_all = "snake_case")]
pub enum Scope {
    Overall,
    Instrument(String),
    Participant(String),
    Item(String),
}

impl Scope {
    /// agreement.parquet's `scope` column.
    pub fn kind(&self) -> &'static str {
        match self {
            Scope::Overall => "overall",
            Scope::Instrument(_) => "instrument",
            Scope::Participant(_) => "participant",
            Scope::Item(_) => "item",
        }
    }

    /// agreement.parquet's `id` column: the instrument, participant or item; empty
    /// for the overall scope.
    pub fn id(&self) -> &str {
        match self {
            Scope::Overall => "",
            Scope::Instrument(id) | Scope::Participant(id) | Scope::Item(id) => id,
        }
    }

    /// The scope of an agreement.parquet row; `None` for a kind it does not know.
    pub fn parse(kind: &str, id: &str) -> Option<Scope> {
        let id = id.to_string();
        match kind {
            "overall" => Some(Scope::Overall),
            "instrument" => Some(Scope::Instrument(id)),
            "participant" => Some(Scope::Participant(id)),
            "item" => Some(Scope::Item(id)),
            _ => None,
        }
    }

    /// How a summary names it: `all items`, or the id.
    pub fn label(&self) -> &str {
        match self {
            Scope::Overall => "all items",
            other => other.id(),
        }
    }
}

/// How much a QC finding or an agreement gate matters: an error refuses the release
/// (unless waived), a warning is recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    Error,
    Warning,
}

impl Severity {
    pub const ALL: [Severity; 2] = [Severity::Error, Severity::Warning];

    pub const fn name(self) -> &'static str {
        match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
        }
    }

    pub fn parse(name: &str) -> Option<Severity> {
        Severity::ALL.into_iter().find(|s| s.name() == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scope_reads_back_as_it_is_written() {
        for scope in [
            Scope::Overall,
            Scope::Instrument("ARAT".into()),
            Scope::Participant("P01".into()),
            Scope::Item("arat_01".into()),
        ] {
            assert_eq!(Scope::parse(scope.kind(), scope.id()), Some(scope.clone()));
            assert_eq!(schema_json(&scope)["scope"], scope.kind());
        }
        assert_eq!(Scope::parse("session", "x"), None);
        assert_eq!(Scope::Overall.label(), "all items");
    }

    #[test]
    fn a_severity_reads_back_as_serde_writes_it() {
        for s in Severity::ALL {
            assert_eq!(Severity::parse(&crate::serde_name(&s)), Some(s));
        }
        assert_eq!(Severity::parse("fatal"), None);
    }

    fn schema_json(scope: &Scope) -> serde_json::Value {
        serde_json::to_value(scope).unwrap()
    }
}
