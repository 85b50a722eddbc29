//! `datagrace from fit` and `from grid`: fit one recording's fROM and write the model as
//! JSON; evaluate a model on a mesh and write the grid as Parquet (docs/from.md).

use crate::DatasetsError;
use from::grid::{decision_on_mesh, Mesh};
use from::svm::{fit, OneClassSvm, Point, SvmParams};
use ingest::angle_series::dof_columns;
use ingest::angles::recording_angles;
use ingest::study::Study;
use schema::error::{FileError, Location};
use schema::Convention;
use serde::{Deserialize, Serialize};
use std::path::Path;
use takes::{read_recording, Recording};

/// A fitted fROM model as stored in MODEL.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FromModel {
    pub format: String,
    pub source: String,
    pub convention: String,
    /// Column names of the four DOFs, in order.
    pub dofs: Vec<String>,
    pub unit: String,
    pub gamma: f64,
    pub nu: f64,
    pub tol: f64,
    pub rho: f64,
    /// Frames the fit used (usable frames of the recording).
    pub n_train: usize,
    /// Frames of the recording that were not usable (missing or implausible).
    pub n_excluded: usize,
    pub iterations: usize,
    /// Per-DOF minimum and maximum over the training frames.
    pub bounds: Bounds,
    pub support_vectors: Vec<Point>,
    pub dual_coef: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    pub min: Point,
    pub max: Point,
}

pub const MODEL_FORMAT: &str = "datagrace-from-model-1";

/// The usable frames of a recording, as fit input: for takes in the study's convention,
/// for solved-angle tables in their own.
pub fn training_frames(
    path: &Path,
    study: &Study,
) -> Result<(Convention, Vec<Point>, usize), DatasetsError> {
    let recording = read_recording(path)?;
    let convention = match &recording {
        Recording::Take(_) | Recording::Coordinates(_) => study.kinematics.convention,
        Recording::Angles(table) => table.convention,
    };
    let series = recording_angles(&recording, study, convention)?;
    let kept: Vec<Point> = series
        .values
        .iter()
        .zip(&series.flags)
        .filter(|(_, f)| f.usable())
        .map(|(v, _)| *v)
        .collect();
    let excluded = series.values.len() - kept.len();
    Ok((convention, kept, excluded))
}

impl FromModel {
    pub fn fit_recording(
        path: &Path,
        study: &Study,
        params: &SvmParams,
    ) -> Result<FromModel, DatasetsError> {
        let (convention, frames, n_excluded) = training_frames(path, study)?;
        let svm = fit(&frames, params).map_err(DatasetsError::svm(path))?;
        let bounds = Bounds {
            min: std::array::from_fn(|d| frames.iter().map(|f| f[d]).fold(f64::INFINITY, f64::min)),
            max: std::array::from_fn(|d| {
                frames
                    .iter()
                    .map(|f| f[d])
                    .fold(f64::NEG_INFINITY, f64::max)
            }),
        };
        Ok(FromModel {
            format: MODEL_FORMAT.into(),
            source: path.display().to_string(),
            convention: schema::serde_name(&convention),
            dofs: dof_columns(convention).map(String::from).to_vec(),
            unit: "deg".into(),
            gamma: svm.gamma,
            nu: svm.nu,
            tol: params.tol,
            rho: svm.rho,
            n_train: svm.n_train,
            n_excluded,
            iterations: svm.iterations,
            bounds,
            support_vectors: svm.support,
            dual_coef: svm.coef,
        })
    }

    pub fn svm(&self) -> OneClassSvm {
        OneClassSvm {
            gamma: self.gamma,
            nu: self.nu,
            rho: self.rho,
            support: self.support_vectors.clone(),
            coef: self.dual_coef.clone(),
            support_index: vec![],
            n_train: self.n_train,
            iterations: self.iterations,
            cache_peak_bytes: 0,
        }
    }

    pub fn load(path: &Path) -> Result<FromModel, DatasetsError> {
        let text = std::fs::read_to_string(path).map_err(|e| DatasetsError::io(path, e))?;
        let model: FromModel = serde_json::from_str(&text).map_err(|e| {
            let line = Location::Line(e.line() as u64);
            FileError::invalid(path, line, format!("not a datagrace fROM model: {e}"))
        })?;
        let refuse = |reason: String| Err(DatasetsError::refused(path, reason));
        if model.format != MODEL_FORMAT {
            return refuse(format!("format `{}` is not `{MODEL_FORMAT}`", model.format));
        }
        if model.support_vectors.len() != model.dual_coef.len() || model.dofs.len() != 4 {
            return refuse(
                "support_vectors and dual_coef differ in length, or dofs is not four names".into(),
            );
        }
        let finite = model
            .support_vectors
            .iter()
            .flatten()
            .chain(&model.dual_coef)
            .all(|v| v.is_finite());
        if !(finite && model.rho.is_finite() && model.gamma.is_finite() && model.gamma > 0.0) {
            return refuse(
                "gamma, rho, support vectors and coefficients must be finite (gamma > 0)".into(),
            );
        }
        Ok(model)
    }

    pub fn save(&self, path: &Path) -> Result<(), DatasetsError> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| DatasetsError::io(path, std::io::Error::other(e)))?;
        schema::output::write_atomically(path, |w| std::io::Write::write_all(w, text.as_bytes()))?;
        Ok(())
    }

    pub fn grid(&self, mesh: &Mesh) -> Vec<f64> {
        decision_on_mesh(&self.svm(), mesh)
    }
}
