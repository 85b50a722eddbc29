//! scores' integration tests, one module per area, linked as one binary.

mod redcap;
mod sheets;
