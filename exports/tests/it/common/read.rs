//! Exported files read back as typed values, each format with its own reader: Parquet and
//! Arrow IPC with arrow-rs, CSV with the csv crate, JSON lines with serde_json; text cells
//! are parsed to the type the Parquet export gives the column, as a dataframe reader would.

// Each test binary compiles this module and uses a part of it.
#![allow(dead_code)]

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, Int64Type, UInt32Type, UInt64Type, UInt8Type};
use arrow_array::{Array, RecordBatch};
use arrow_schema::{DataType, SchemaRef};
use std::path::Path;

/// One cell. Floats compare by their bits: a format that rounds a number differs.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Value {
    Null,
    Bool(bool),
    Int(i128),
    Float(u64),
    Text(String),
}

/// A row's cells in the order of the Parquet export's columns.
pub type Row = Vec<Value>;
pub type RowIter = Box<dyn Iterator<Item = Row>>;

pub fn parquet_schema(path: &Path) -> SchemaRef {
    let file = std::fs::File::open(path).unwrap();
    parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .schema()
        .clone()
}

/// The position of column `name` in `schema`.
pub fn index(schema: &SchemaRef, name: &str) -> usize {
    schema
        .index_of(name)
        .unwrap_or_else(|_| panic!("no column {name}"))
}

/// The rows of a Parquet file, streamed.
pub fn parquet_rows(path: &Path) -> RowIter {
    let file = std::fs::File::open(path).unwrap();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap();
    batch_rows(reader.map(Result::unwrap))
}

/// The rows of an Arrow IPC file in the column order of `schema`, streamed.
pub fn arrow_rows(path: &Path, schema: &SchemaRef) -> RowIter {
    let file = std::fs::File::open(path).unwrap();
    let reader = arrow_ipc::reader::FileReader::try_new(file, None).unwrap();
    let order: Vec<usize> = schema
        .fields()
        .iter()
        .map(|f| index(&reader.schema(), f.name()))
        .collect();
    Box::new(
        batch_rows(reader.map(Result::unwrap))
            .map(move |r| order.iter().map(|c| r[*c].clone()).collect()),
    )
}

fn batch_rows(batches: impl Iterator<Item = RecordBatch> + 'static) -> RowIter {
    Box::new(batches.flat_map(|b| {
        (0..b.num_rows()).map(move |k| b.columns().iter().map(|c| arrow_value(c, k)).collect())
    }))
}

fn arrow_value(a: &dyn Array, k: usize) -> Value {
    if a.is_null(k) {
        return Value::Null;
    }
    match a.data_type() {
        DataType::Boolean => Value::Bool(a.as_boolean().value(k)),
        DataType::Utf8 => Value::Text(a.as_string::<i32>().value(k).to_string()),
        DataType::Float64 => Value::Float(a.as_primitive::<Float64Type>().value(k).to_bits()),
        DataType::Int64 => Value::Int(a.as_primitive::<Int64Type>().value(k).into()),
        DataType::UInt64 => Value::Int(a.as_primitive::<UInt64Type>().value(k).into()),
        DataType::UInt32 => Value::Int(a.as_primitive::<UInt32Type>().value(k).into()),
        DataType::UInt8 => Value::Int(a.as_primitive::<UInt8Type>().value(k).into()),
        other => panic!("no test reads {other} columns"),
    }
}

/// The rows of a CSV file with a header, its cells parsed as the columns of `schema` and
/// put in its order, streamed.
pub fn csv_rows(path: &Path, schema: &SchemaRef) -> RowIter {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    let order: Vec<usize> = schema
        .fields()
        .iter()
        .map(|f| header.iter().position(|h| h == f.name()).unwrap())
        .collect();
    let schema = schema.clone();
    Box::new(reader.into_records().map(move |r| {
        let r = r.unwrap();
        schema
            .fields()
            .iter()
            .zip(&order)
            .map(|(f, c)| match &r[*c] {
                "" if *f.data_type() != DataType::Utf8 => Value::Null,
                cell => parse(cell, f.data_type()),
            })
            .collect()
    }))
}

/// The rows of a JSON-lines file, one object per line, its values read as the columns of
/// `schema` and put in its order, streamed.
pub fn jsonl_rows(path: &Path, schema: &SchemaRef) -> RowIter {
    use std::io::BufRead;
    let lines = std::io::BufReader::new(std::fs::File::open(path).unwrap()).lines();
    let schema = schema.clone();
    Box::new(lines.map(move |line| {
        let object: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(&line.unwrap()).unwrap();
        assert_eq!(object.len(), schema.fields().len(), "one key per column");
        schema
            .fields()
            .iter()
            .map(|f| match &object[f.name()] {
                serde_json::Value::Null => Value::Null,
                serde_json::Value::String(s) => parse(s, f.data_type()),
                other => parse(&other.to_string(), f.data_type()),
            })
            .collect()
    }))
}

fn parse(cell: &str, t: &DataType) -> Value {
    match t {
        DataType::Boolean => Value::Bool(cell.parse().unwrap()),
        DataType::Utf8 => Value::Text(cell.to_string()),
        DataType::Float64 => Value::Float(cell.parse::<f64>().unwrap().to_bits()),
        _ => Value::Int(cell.parse().unwrap()),
    }
}
