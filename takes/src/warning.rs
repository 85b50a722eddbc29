//! What a reader accepted but a user should know, typed: a take's warnings.

use serde::Serialize;

/// A C3D header field and its parameter disagree, and which of the two the data section
/// bears out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadValue {
    /// The parameter's value is read.
    Parameter,
    /// The header's value is read: the data section holds that many.
    Header,
}

/// What a reader accepted but a user should know. Serialized as its message, as
/// `inspect --json` has always carried warnings.
#[derive(Debug, Clone, PartialEq)]
pub enum TakeWarning {
    /// A count the header gives and a parameter gives differently (`POINT:USED`,
    /// `POINT:FRAMES`, the analog samples per frame).
    CountDisagrees {
        name: &'static str,
        parameter: usize,
        header: usize,
        read: ReadValue,
    },
    /// `POINT:SCALE` and the header's scale differ for float samples (residuals only).
    ScaleDisagrees { parameter: f64, header: f64 },
    /// `POINT:RATE` and the header's rate differ; the parameter is read.
    RateDisagrees { parameter: f64, header: f64 },
    /// No `POINT:UNITS`: positions are read as mm.
    NoUnits,
    /// Parameters given more than once; the first of each is read.
    RepeatedParameters { count: usize, first: String },
}

impl std::fmt::Display for TakeWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TakeWarning::CountDisagrees {
                name,
                parameter,
                header,
                read: ReadValue::Parameter,
            } => write!(f, "{name} is {parameter}, the header says {header}: {name} is read"),
            TakeWarning::CountDisagrees {
                name,
                parameter,
                header,
                read: ReadValue::Header,
            } => write!(
                f,
                "{name} is {parameter}, the header says {header}: the data section holds the header's {header}, which is read"
            ),
            TakeWarning::ScaleDisagrees { parameter, header } => write!(
                f,
                "POINT:SCALE is {parameter}, the header says {header}: POINT:SCALE is read (it scales residuals only)"
            ),
            TakeWarning::RateDisagrees { parameter, header } => write!(
                f,
                "POINT:RATE is {parameter} Hz, the header says {header} Hz: POINT:RATE is read"
            ),
            TakeWarning::NoUnits => write!(f, "POINT:UNITS is missing: positions are read as mm"),
            TakeWarning::RepeatedParameters { count, first } => write!(
                f,
                "{count} parameters are given more than once ({first} …); the first of each is read"
            ),
        }
    }
}

impl Serialize for TakeWarning {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}
