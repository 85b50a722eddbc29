//! `datagrace convert TAKE --out FILE`: any take to a table (Parquet, CSV) or a TRC.

use super::{output_extension, Outcome};
use std::path::PathBuf;
use takes::mcap_out::write_take_mcap;
use takes::table::{write_c3d, write_table_csv, write_trc, TakeTable};
use takes::{read_recording, Recording};

/// Convert a take (Motive CSV, C3D, TRC, MCAP) to one row per frame — frame, time_s,
/// then every marker's x, y, z in mm and every bone's quaternion and position — as
/// Parquet or CSV; its markers to a TRC file for OpenSim or a C3D file (with the take's
/// subject measures); or all of it but rigid bodies to an MCAP take. Lab axes are the file's.
#[derive(clap::Args)]
pub struct Args {
    /// The take.
    take: PathBuf,
    /// Output file: .parquet, .csv, .trc, .c3d or .mcap. An existing file is never overwritten.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: Args) -> Outcome {
    let extension = output_extension(&a.out, &["parquet", "csv", "trc", "c3d", "mcap"])?;
    if a.out.exists() {
        return Err(super::Failure::Data(
            format!(
                "{}: exists; convert never overwrites — remove it or choose another --out",
                a.out.display()
            )
            .into(),
        ));
    }
    let Recording::Take(take) = read_recording(&a.take)? else {
        return Err(super::Failure::Data(
            format!(
                "{}: a solved-angle table is a table already; convert reads motion capture takes",
                a.take.display()
            )
            .into(),
        ));
    };
    let table = TakeTable::new(&take)?;
    let mut note = String::new();
    let left_out = match extension {
        "parquet" => {
            parquet_out::take::write_take_parquet(&table, &a.out)?;
            0
        }
        "csv" => {
            write_table_csv(&table, &a.out)?;
            0
        }
        "trc" => write_trc(&table, &a.out)?,
        "c3d" => write_c3d(&table, &a.out)?,
        _ => {
            let rigid = write_take_mcap(&take, &a.out)?;
            if rigid > 0 {
                note =
                    format!("; {rigid} rigid bodies left out (MCAP takes hold bones and markers)");
            }
            0
        }
    };
    if left_out > 0 {
        note = format!("; {left_out} bones and rigid bodies left out ({extension} holds markers)");
    }
    println!(
        "wrote {}: {} frames, {} markers, {} bones and rigid bodies{note}",
        a.out.display(),
        table.rows(),
        table.marker_columns / 3,
        table.bones_and_rigid_bodies()
    );
    Ok(())
}
