//! frames.parquet spliced from users' encoded frames reads back, through parquet's own
//! Arrow reader, as the rows of every user in order: ids, angles with their nulls, flags,
//! and statistics that cover the row group.

use arrow_array::{Array, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray};
use datasets::frames_table::{write_frames, UserFrames};
use ingest::angle_series::{dof_columns, AngleSeries, FrameFlags};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::file::statistics::Statistics;
use schema::{ConditionId, Convention, ParticipantId, Table, UserId};
use std::sync::Arc;

/// `n` frames whose angles encode the user `k` and the frame, every third one missing.
fn series(k: usize, n: usize) -> AngleSeries {
    AngleSeries {
        convention: Convention::Isb,
        frames: (0..n as i64).collect(),
        times: (0..n).map(|i| i as f64 / 100.0).collect(),
        values: (0..n)
            .map(|i| {
                if i % 3 == 2 {
                    [f64::NAN; 4]
                } else {
                    std::array::from_fn(|d| (1000 * k + i) as f64 + d as f64 / 10.0)
                }
            })
            .collect(),
        flags: (0..n)
            .map(|i| FrameFlags {
                missing: i % 3 == 2,
                ..FrameFlags::default()
            })
            .collect(),
    }
}

fn user(p: &str, c: &str) -> UserId {
    UserId {
        participant: ParticipantId(p.to_string()),
        condition: ConditionId(c.to_string()),
    }
}

fn read(path: &std::path::Path) -> (Vec<RecordBatch>, parquet::file::metadata::ParquetMetaData) {
    let reader = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(path).unwrap())
        .unwrap()
        .with_batch_size(1 << 20);
    let metadata = reader.metadata().as_ref().clone();
    (
        reader.build().unwrap().map(Result::unwrap).collect(),
        metadata,
    )
}

fn column<'a, T: 'static>(b: &'a RecordBatch, name: &str) -> &'a T {
    b.column_by_name(name)
        .unwrap()
        .as_any()
        .downcast_ref::<T>()
        .unwrap()
}

#[test]
fn users_frames_spliced_read_back_as_their_rows_in_order() {
    let users = [user("P01", "C1"), user("P01", "C2"), user("P02", "C1")];
    let sizes = [5, 0, 7];
    let encoded: Vec<UserFrames> = users
        .iter()
        .zip(sizes)
        .enumerate()
        .map(|(k, (_, n))| UserFrames::encode(&series(k, n)).unwrap())
        .collect();
    let pairs: Vec<(&UserId, &UserFrames)> = users.iter().zip(&encoded).collect();
    let dofs = dof_columns(Convention::Isb);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frames.parquet");
    write_frames(&path, Arc::new(Table::Frames.schema(&dofs)), &pairs).unwrap();

    let (batches, metadata) = read(&path);
    let [b] = batches.as_slice() else {
        panic!("{} batches", batches.len())
    };
    assert_eq!(b.num_rows(), 12);
    let ids = column::<StringArray>(b, "user_id");
    let conditions = column::<StringArray>(b, "condition_id");
    assert_eq!(ids.value(0), "P01-C1");
    assert_eq!(ids.value(4), "P01-C1");
    assert_eq!(ids.value(5), "P02-C1", "a user without frames has no rows");
    assert_eq!(conditions.value(11), "C1");
    let frame = column::<Int64Array>(b, "frame");
    assert_eq!(
        frame.values().to_vec(),
        [0, 1, 2, 3, 4, 0, 1, 2, 3, 4, 5, 6]
    );
    let first = column::<Float64Array>(b, dofs[0]);
    assert_eq!(first.value(1), 1.0);
    assert!(first.is_null(2));
    assert_eq!(first.value(6), 2001.0, "the third user's second frame");
    assert_eq!(first.null_count(), 1 + 2);
    let missing = column::<BooleanArray>(b, "missing");
    assert!(
        missing.value(7) && !missing.value(8),
        "the third user's frames 2 and 3"
    );

    let group = metadata.row_group(0);
    let stats = |name: &str| {
        let c = group
            .columns()
            .iter()
            .find(|c| c.column_path().string() == name)
            .unwrap();
        c.statistics().unwrap().clone()
    };
    let Statistics::ByteArray(user_stats) = stats("user_id") else {
        panic!("user_id statistics")
    };
    assert_eq!(user_stats.min_opt().unwrap().as_utf8().unwrap(), "P01-C1");
    assert_eq!(user_stats.max_opt().unwrap().as_utf8().unwrap(), "P02-C1");
    let Statistics::Double(angle) = stats(dofs[0]) else {
        panic!("angle statistics")
    };
    assert_eq!(
        (angle.min_opt(), angle.max_opt()),
        (Some(&0.0), Some(&2006.0))
    );
    assert_eq!(angle.null_count_opt(), Some(3));
}

#[test]
fn a_row_group_closes_after_the_user_that_fills_it() {
    let rows = parquet_out::ROWS_PER_GROUP;
    let users = [user("P01", "C1"), user("P01", "C2"), user("P01", "C3")];
    let sizes = [rows - 10, 20, 30];
    let encoded: Vec<UserFrames> = sizes
        .iter()
        .enumerate()
        .map(|(k, &n)| UserFrames::encode(&series(k, n)).unwrap())
        .collect();
    let pairs: Vec<(&UserId, &UserFrames)> = users.iter().zip(&encoded).collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frames.parquet");
    let dofs = dof_columns(Convention::Isb);
    write_frames(&path, Arc::new(Table::Frames.schema(&dofs)), &pairs).unwrap();
    let (_, metadata) = read(&path);
    let groups: Vec<i64> = metadata.row_groups().iter().map(|g| g.num_rows()).collect();
    assert_eq!(groups, [rows as i64 + 10, 30]);
}

#[test]
fn bytes_that_are_not_a_users_frames_are_refused() {
    assert!(UserFrames::from_file(bytes::Bytes::from_static(b"PAR1 not parquet")).is_err());
    let one = UserFrames::encode(&series(0, 4)).unwrap();
    let mut truncated = one.file().to_vec();
    truncated.truncate(truncated.len() / 2);
    assert!(UserFrames::from_file(bytes::Bytes::from(truncated)).is_err());
}
