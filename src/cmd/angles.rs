//! `datagrace angles TAKE --out FILE`: joint angles per frame of one take.

use super::{by_name, load_study, output_extension, Outcome};
use ingest::study::Convention;
use std::path::PathBuf;

/// Joint angles per frame of one take, with flags, to CSV or Parquet.
#[derive(clap::Args)]
pub struct Args {
    /// The take (Motive CSV with bones, or MCAP) or solved-angle table.
    take: PathBuf,
    /// Angle convention of the output.
    #[arg(long, value_parser = by_name::<Convention>(), default_value = "isb")]
    convention: Convention,
    /// Output file, .csv or .parquet.
    #[arg(long)]
    out: PathBuf,
    /// Study definition for the bone alignment and plausible ranges (default: DataGRACE's).
    #[arg(long)]
    study: Option<PathBuf>,
}

pub fn run(a: Args) -> Outcome {
    let extension = output_extension(&a.out, &["csv", "parquet"])?;
    let study = load_study(a.study.as_deref())?;
    let recording = ingest::take::read_recording(&a.take)?;
    let series = ingest::angles::recording_angles(&recording, &study, a.convention)?;
    if extension == "parquet" {
        datasets::angles_parquet::write_angles_parquet(&series, &a.out)?;
    } else {
        ingest::angles::write_angles_csv(&series, &a.out)?;
    }
    println!(
        "wrote {}: {} frames, {} usable ({} missing, {} implausible, {} at gimbal lock)",
        a.out.display(),
        series.frames.len(),
        series.usable_frames(),
        series.count(|f| f.missing),
        series.count(|f| f.implausible),
        series.count(|f| f.gimbal_lock)
    );
    Ok(())
}
