//! `datagrace from fit|grid`: one recording's fROM, and a model on a mesh.

use super::{load_study, output_extension, Failure, Outcome};
use datasets::fits::grid_parquet::write_grid;
use datasets::fits::model::FromModel;
use from::grid::Mesh;
use from::svm::SvmParams;
use std::path::PathBuf;

/// fROM completion: fit a one-class SVM to a recording, evaluate it on a grid.
#[derive(clap::Subcommand)]
pub enum Command {
    Fit(FitArgs),
    Grid(GridArgs),
}

impl Command {
    pub fn run(self) -> Outcome {
        match self {
            Command::Fit(a) => fit(a),
            Command::Grid(a) => grid(a),
        }
    }
}

/// Fit one recording's fROM (a take or a solved-angle table) and write MODEL.json.
#[derive(clap::Args)]
pub struct FitArgs {
    /// A take or a solved-angle table.
    angles: PathBuf,
    /// The model file to write (JSON).
    #[arg(long)]
    out: PathBuf,
    /// RBF kernel width γ, 1/deg².
    #[arg(long, default_value_t = 0.0003)]
    gamma: f64,
    /// ν: upper bound on the fraction of outliers, in (0, 1].
    #[arg(long, default_value_t = 0.01)]
    nu: f64,
    /// SMO stopping tolerance (libsvm's eps).
    #[arg(long, default_value_t = 1e-3)]
    tol: f64,
    /// Study definition for takes (default: DataGRACE's).
    #[arg(long)]
    study: Option<PathBuf>,
}

/// Evaluate MODEL.json on a mesh between --min and --max and write it as Parquet.
#[derive(clap::Args)]
pub struct GridArgs {
    /// A model written by `from fit`.
    model: PathBuf,
    /// Lower corner: four comma-separated angles, degrees.
    #[arg(long, value_parser = parse_corner, allow_hyphen_values = true)]
    min: [f64; 4],
    /// Upper corner: four comma-separated angles, degrees, none below --min.
    #[arg(long, value_parser = parse_corner, allow_hyphen_values = true)]
    max: [f64; 4],
    /// Mesh points per DOF, 1–200.
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u16).range(1..=200))]
    steps: u16,
    /// Output file (.parquet).
    #[arg(long)]
    out: PathBuf,
}

fn fit(a: FitArgs) -> Outcome {
    let study = load_study(a.study.as_deref())?;
    let params = SvmParams {
        gamma: a.gamma,
        nu: a.nu,
        tol: a.tol,
        ..SvmParams::default()
    };
    let model = FromModel::fit_recording(&a.angles, &study, &params)?;
    model.save(&a.out)?;
    println!(
        "wrote {}: {} training frames ({} excluded), {} support vectors, rho {:.6}, {} iterations",
        a.out.display(),
        model.n_train,
        model.n_excluded,
        model.support_vectors.len(),
        model.rho,
        model.iterations
    );
    Ok(())
}

fn grid(a: GridArgs) -> Outcome {
    output_extension(&a.out, &["parquet"])?;
    if let Some(d) = (0..4).find(|&d| a.min[d] > a.max[d]) {
        return Err(Failure::Usage(format!(
            "--min {} exceeds --max {} in DOF {}",
            a.min[d],
            a.max[d],
            d + 1
        )));
    }
    let mesh = Mesh {
        min: a.min,
        max: a.max,
        steps: a.steps.into(),
    };
    let model = FromModel::load(&a.model)?;
    let decision = model.grid(&mesh);
    write_grid(&a.out, &mesh, &model.dofs, &decision)?;
    let inside = decision.iter().filter(|&&v| v > 0.0).count();
    println!(
        "wrote {}: {} mesh points, {inside} inside the fROM",
        a.out.display(),
        decision.len()
    );
    Ok(())
}

fn parse_corner(text: &str) -> Result<[f64; 4], String> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .map_err(|_| format!("`{v}` is not a number"))
        })
        .collect::<Result<_, _>>()?;
    let corner: [f64; 4] = values
        .try_into()
        .map_err(|v: Vec<f64>| format!("four angles expected, got {}", v.len()))?;
    if corner.iter().all(|v| v.is_finite()) {
        Ok(corner)
    } else {
        Err("angles must be finite".into())
    }
}
