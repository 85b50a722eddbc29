//! Angles written as Parquet carry every frame, their units, and nulls for missing angles.

use ingest::angle_series::{AngleSeries, FrameFlags};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet_out::angles::write_angles_parquet;
use schema::Convention;

#[test]
fn frames_units_and_missing_angles_survive_the_round_trip() {
    let series = AngleSeries {
        convention: Convention::Isb,
        frames: vec![0, 1, 3],
        times: vec![0.0, 1.0 / 120.0, 3.0 / 120.0],
        values: vec![
            [10.0, 20.0, 30.0, 40.0],
            [f64::NAN; 4],
            [11.0, 21.0, 31.0, 41.0],
        ],
        flags: vec![
            FrameFlags::default(),
            FrameFlags {
                missing: true,
                ..FrameFlags::default()
            },
            FrameFlags::default(),
        ],
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("angles.parquet");
    write_angles_parquet(&series, None, &path).unwrap();
    let reader =
        ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&path).unwrap()).unwrap();
    let schema = reader.schema().clone();
    let elevation = schema.field_with_name("elevation_deg").unwrap();
    assert_eq!(elevation.metadata()["unit"], "deg");
    assert_eq!(
        schema.field_with_name("time_s").unwrap().metadata()["unit"],
        "s"
    );
    let batches: Vec<_> = reader.build().unwrap().map(Result::unwrap).collect();
    let rows: usize = batches.iter().map(|b| b.num_rows()).sum();
    assert_eq!(rows, 3);
    let column = batches[0].column_by_name("elevation_deg").unwrap();
    assert_eq!(column.null_count(), 1);
    let usable = batches[0].column_by_name("usable").unwrap();
    let usable = usable
        .as_any()
        .downcast_ref::<arrow_array::BooleanArray>()
        .unwrap();
    assert_eq!((usable.value(0), usable.value(1)), (true, false));
}
