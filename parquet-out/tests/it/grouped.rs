//! Row groups whose constant columns are built whole read back, in parquet's own reader,
//! as the values they stand for: texts, numbers, zeros and nulls on every row, beside
//! columns encoded from their values, with the statistics parquet's writer would keep.

use arrow_array::{Array, ArrayRef, Float64Array, RecordBatch, StringArray, UInt32Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::file::statistics::Statistics;
use parquet_out::grouped::{write_row_groups, GroupColumn, RowGroup};
use std::sync::Arc;

fn schema() -> Arc<Schema> {
    Arc::new(Schema::new(vec![
        Field::new("user_id", DataType::Utf8, false),
        Field::new("grid_id", DataType::UInt32, false),
        Field::new("sigma", DataType::Float64, true),
    ]))
}

fn group(user: &str, ids: std::ops::Range<u32>, sigma: Option<f64>) -> RowGroup {
    // The ids in two slices, as a group gathered from two batches gives them.
    let middle = ids.start + (ids.end - ids.start) / 3;
    let slices: Vec<ArrayRef> = [ids.start..middle, middle..ids.end]
        .into_iter()
        .map(|r| Arc::new(UInt32Array::from_iter_values(r)) as ArrayRef)
        .collect();
    RowGroup {
        rows: ids.len(),
        columns: vec![
            GroupColumn::Text(user.into()),
            GroupColumn::Values(slices),
            GroupColumn::Number(sigma),
        ],
    }
}

#[test]
fn constant_columns_read_back_as_their_value_on_every_row() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("grouped.parquet");
    let mut groups = vec![
        group("P01-C1", 0..1000, Some(2.5)),
        group("P01-C2", 1000..1300, None),
        group("P02-C1", 1300..5000, Some(0.0)),
    ]
    .into_iter();
    write_row_groups(&path, schema(), &["grid_id"], || groups.next().map(Ok)).unwrap();

    let file = std::fs::File::open(&path).unwrap();
    let reader = ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
    let metadata = reader.metadata().clone();
    let batches: Vec<RecordBatch> = reader.build().unwrap().map(Result::unwrap).collect();
    let batch = arrow_select::concat::concat_batches(&batches[0].schema(), &batches).unwrap();
    assert_eq!(batch.num_rows(), 5000);
    let users = batch
        .column(0)
        .as_any()
        .downcast_ref::<StringArray>()
        .unwrap();
    let ids = batch
        .column(1)
        .as_any()
        .downcast_ref::<UInt32Array>()
        .unwrap();
    let sigma = batch
        .column(2)
        .as_any()
        .downcast_ref::<Float64Array>()
        .unwrap();
    for row in 0..5000 {
        assert_eq!(ids.value(row), row as u32);
        let (user, want) = match row {
            0..1000 => ("P01-C1", Some(2.5)),
            1000..1300 => ("P01-C2", None),
            _ => ("P02-C1", Some(0.0)),
        };
        assert_eq!(users.value(row), user, "row {row}");
        assert_eq!(
            sigma.is_valid(row).then(|| sigma.value(row)),
            want,
            "row {row}"
        );
    }

    let stats: Vec<&Statistics> = (0..3)
        .map(|g| metadata.row_group(g).column(2).statistics().unwrap())
        .collect();
    let double = |s: &Statistics| match s {
        Statistics::Double(v) => (
            v.min_opt().copied(),
            v.max_opt().copied(),
            s.null_count_opt(),
        ),
        other => panic!("{other:?}"),
    };
    assert_eq!(double(stats[0]), (Some(2.5), Some(2.5), Some(0)));
    assert_eq!(double(stats[1]), (None, None, Some(300)));
    let (min, max, nulls) = double(stats[2]);
    assert!(min.unwrap().is_sign_negative() && max.unwrap().is_sign_positive());
    assert_eq!((min, max, nulls), (Some(0.0), Some(0.0), Some(0)));
}

#[test]
fn a_group_of_the_wrong_shape_leaves_no_file() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("refused.parquet");
    let mut bad = group("P01-C1", 0..10, Some(1.0));
    bad.columns.pop();
    let mut groups = vec![bad].into_iter();
    let refused = write_row_groups(&path, schema(), &["grid_id"], || groups.next().map(Ok));
    assert!(refused
        .unwrap_err()
        .to_string()
        .contains("2 columns for a table of 3"));
    assert!(!path.exists());

    // A constant number in a column that is not a nullable DOUBLE is refused too.
    let mut wrong = group("P01-C1", 0..10, Some(1.0));
    wrong.columns[1] = GroupColumn::Number(Some(1.0));
    let mut groups = vec![wrong].into_iter();
    let refused = write_row_groups(&path, schema(), &["grid_id"], || groups.next().map(Ok));
    assert!(refused
        .unwrap_err()
        .to_string()
        .contains("not a nullable top-level DOUBLE"));
    assert!(!path.exists());
}
