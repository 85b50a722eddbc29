//! Scoring predictions as the paper did, strictly: every wrong row is refused with its row
//! and column, a file made for another release is refused, a subset of folds can be
//! scored, and the paper's baselines score as eval scores the files they write.

use crate::common;

use common::read::Value;
use common::{shared_release, small_release};
use datasets::splits::Scheme;
use evaluator::eval::{evaluate, EvalRequest};
use evaluator::score::EvalWarning;
use reference_models::baseline::{baseline, BaselineRequest, Method};
use reference_models::grace::GraceOptions;
use std::path::{Path, PathBuf};

/// One epoch: what the tests of grace need is its determinism, not its accuracy.
const GRACE: GraceOptions = GraceOptions {
    epochs: 1,
    seed: 0,
    points: reference_models::grace::Points::PerUser(98_304),
};

fn request<'a>(release: &'a Path, predictions: &'a Path) -> EvalRequest<'a> {
    EvalRequest {
        release,
        scheme: Scheme::LeaveOneUserOut,
        seed: None,
        folds: &[],
        predictions,
        threshold: 0.5,
    }
}

/// The release's own labels as a predictions CSV (`user_id,grid_id,label`), every row
/// passed through `edit` (which may drop it).
fn truth_csv(
    release: &Path,
    out: &Path,
    edit: impl Fn(usize, String) -> Option<String>,
) -> PathBuf {
    let labels = common::read::parquet_rows(&release.join("labels.parquet"));
    let mut csv = String::from("user_id,grid_id,label\n");
    for (k, cells) in labels.enumerate() {
        let [Value::Text(user), Value::Int(id), Value::Bool(label)] = &cells[..] else {
            panic!("labels are (user_id, grid_id, label): {cells:?}");
        };
        let row = format!("{user},{id},{}", u8::from(*label));
        if let Some(row) = edit(k, row) {
            csv.push_str(&row);
            csv.push('\n');
        }
    }
    std::fs::write(out, csv).unwrap();
    out.to_path_buf()
}

#[test]
fn perfect_and_one_class_predictions_score_as_the_paper_does() {
    let (tmp, built) = shared_release();
    let perfect = truth_csv(&built.dir, &tmp.path().join("perfect.csv"), |_, r| Some(r));
    let report = evaluate(&request(&built.dir, &perfect)).unwrap();
    assert_eq!(report.folds.len(), 11);
    assert!(
        report
            .folds
            .iter()
            .all(|f| (f.nmcc - 1.0).abs() < 1e-12 && f.users.len() == 1),
        "{report}"
    );
    assert!((report.mean - 1.0).abs() < 1e-12 && report.sd < 1e-12);
    let points: u64 = report
        .folds
        .iter()
        .flat_map(|f| &f.users)
        .map(|u| u.points)
        .sum();
    assert_eq!(points, 11 * built.union_points as u64);
    assert_eq!(
        report.warnings.len(),
        1,
        "a CSV that names no release: {:?}",
        report.warnings
    );
    assert!(matches!(
        report.warnings[0],
        EvalWarning::Unidentified { .. }
    ));
    assert!(report.warnings[0].to_string().contains("names no release"));

    // Everything inside: one predicted class, MCC 0, nMCC 0.5 in every fold.
    let inside = tmp.path().join("inside.csv");
    truth_csv(&built.dir, &inside, |_, r| {
        Some(format!("{}1", &r[..r.len() - 1]))
    });
    let report = evaluate(&request(&built.dir, &inside)).unwrap();
    assert!(report
        .folds
        .iter()
        .all(|f| f.nmcc == 0.5 && f.confusion.tn == 0));

    // Seed 0 holds out the first two participants of the dealt order: the complete ones.
    let benchmark = EvalRequest {
        scheme: Scheme::Benchmark,
        seed: Some(0),
        ..request(&built.dir, &perfect)
    };
    let report = evaluate(&benchmark).unwrap();
    assert_eq!(report.folds.len(), 1);
    assert_eq!(
        report.folds[0].users.len(),
        8,
        "two held-out participants × 4 conditions"
    );
}

/// What a defect does to row `k` of the truth (dropping it with `None`).
type RowEdit = Box<dyn Fn(usize, String) -> Option<String>>;

#[test]
fn wrong_rows_are_refused_with_their_line_and_column() {
    let (tmp, built) = shared_release();
    let union = built.union_points;
    // Line 2 is the first data row (P01-C1's first point); rows are users × Θ_union points.
    let cases: Vec<(&str, RowEdit, &str)> = vec![
        (
            "a duplicate row",
            Box::new(|k, r| Some(if k == 1 { format!("{r}\n{r}") } else { r })),
            "line 4, column `grid_id`: a second prediction for user",
        ),
        (
            "an unknown user",
            Box::new(|k, r| {
                let (_, rest) = r.split_once(',').unwrap();
                Some(if k == 2 { format!("P09-C1,{rest}") } else { r })
            }),
            "line 4, column `user_id`: user `P09-C1` is not in the release",
        ),
        (
            "a point outside Θ_union",
            Box::new(|k, r| {
                let mut cells: Vec<String> = r.split(',').map(String::from).collect();
                if k == 0 {
                    cells[1] = "99999999".into();
                }
                Some(cells.join(","))
            }),
            "line 2, column `grid_id`: 99999999 is not a Θ_union point",
        ),
        (
            "a label of 2",
            Box::new(|k, r| {
                Some(if k == 5 {
                    format!("{}2", &r[..r.len() - 1])
                } else {
                    r
                })
            }),
            "line 7, column `label`: 2 is not 0 or 1",
        ),
        (
            "a missing point",
            Box::new(move |k, r| (k != union + 3).then_some(r)),
            "no prediction for 1 Θ_union points of test user",
        ),
    ];
    for (what, edit, says) in cases {
        let path = truth_csv(&built.dir, &tmp.path().join("wrong.csv"), edit);
        let e = evaluate(&request(&built.dir, &path))
            .unwrap_err()
            .to_string();
        assert!(e.contains(says), "{what}: {e}");
        assert!(e.contains("wrong.csv"), "{what} names the file: {e}");
    }
    let first_row = truth_csv(&built.dir, &tmp.path().join("first.csv"), |k, r| {
        (k == 0).then_some(r)
    });
    let first_row = std::fs::read_to_string(first_row).unwrap();
    let (user_and_point, _) = first_row.lines().nth(1).unwrap().rsplit_once(',').unwrap();
    for probability in ["NaN", "1.7", "-0.1"] {
        let path = tmp.path().join("probability.csv");
        let text = format!("user_id,grid_id,probability\n{user_and_point},{probability}\n");
        std::fs::write(&path, text).unwrap();
        let e = evaluate(&request(&built.dir, &path))
            .unwrap_err()
            .to_string();
        let says = format!("line 2, column `probability`: {probability} is not in [0, 1]");
        assert!(e.contains(&says), "probability {probability}: {e}");
    }
}

#[test]
fn a_subset_of_folds_can_be_scored_and_rows_of_others_are_reported() {
    let (tmp, built) = shared_release();
    let union = built.union_points;
    // Only the first user's rows: fold 0 of leave-one-user-out.
    let first = truth_csv(&built.dir, &tmp.path().join("first.csv"), move |k, r| {
        (k < union).then_some(r)
    });
    let e = evaluate(&request(&built.dir, &first))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no prediction for") && e.contains("--fold"),
        "{e}"
    );
    let fold0 = EvalRequest {
        folds: &[0],
        ..request(&built.dir, &first)
    };
    let report = evaluate(&fold0).unwrap();
    assert_eq!(report.folds.len(), 1);
    let first_user = std::fs::read_to_string(&first).unwrap();
    let first_user = first_user
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap();
    assert_eq!(report.folds[0].users[0].user_id.to_string(), first_user);

    let all = truth_csv(&built.dir, &tmp.path().join("all.csv"), |_, r| Some(r));
    let report = evaluate(&EvalRequest {
        folds: &[0, 2],
        ..request(&built.dir, &all)
    })
    .unwrap();
    assert_eq!(
        report.folds.iter().map(|f| f.fold).collect::<Vec<_>>(),
        [0, 2]
    );
    let ignored = 9 * union;
    assert!(
        report
            .warnings
            .contains(&EvalWarning::RowsNotScored(ignored as u64)),
        "{:?}",
        report.warnings
    );
    let e = evaluate(&EvalRequest {
        folds: &[40],
        ..request(&built.dir, &all)
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("leave-one-user-out has no fold 40 (folds 0–10)"),
        "{e}"
    );
}

#[test]
fn baselines_score_as_eval_scores_their_files_and_name_their_release() {
    let (tmp, built) = shared_release();
    for (method, file) in [
        (Method::UserAgnostic, "agnostic.parquet"),
        (Method::Condition, "condition.csv"),
    ] {
        let out = tmp.path().join(file);
        let louo = BaselineRequest {
            release: &built.dir,
            scheme: Scheme::LeaveOneUserOut,
            seed: None,
            method,
            neighbours: 5,
            grace: GRACE,
            out: &out,
            force: false,
        };
        let made = baseline(&louo).unwrap();
        assert_eq!(made.rows, 11 * built.union_points as u64);
        let scored = evaluate(&request(&built.dir, &out)).unwrap();
        assert!(scored.warnings.is_empty(), "{:?}", scored.warnings);
        assert_eq!(scored.mean, made.report.mean, "{method:?}");
        for (a, b) in scored.folds.iter().zip(&made.report.folds) {
            assert_eq!(a.confusion, b.confusion);
        }
        assert!(
            made.report.mean > 0.5,
            "{method:?} beats chance: {}",
            made.report
        );
        let e = baseline(&louo)
            .err()
            .expect("an existing output is refused")
            .to_string();
        assert!(e.contains("--force"), "{e}");
    }
    // With no training user of the test user's condition, `condition` is `user-agnostic`.
    let held_out = |method, file: &str| {
        baseline(&BaselineRequest {
            release: &built.dir,
            scheme: Scheme::HeldOutCondition,
            seed: None,
            method,
            neighbours: 5,
            grace: GRACE,
            out: &tmp.path().join(file),
            force: true,
        })
        .unwrap()
        .report
        .mean
    };
    assert_eq!(
        held_out(Method::UserAgnostic, "hoc-a.parquet"),
        held_out(Method::Condition, "hoc-c.parquet")
    );

    // A file made for release 1.0.0 does not score against 1.0.1.
    let other = tempfile::tempdir().unwrap();
    let next = small_release(other.path(), "1.0.1");
    let e = evaluate(&request(&next.dir, &tmp.path().join("agnostic.parquet")))
        .unwrap_err()
        .to_string();
    assert!(e.contains("made for release") && e.contains("1.0.0"), "{e}");
}

/// parquet-mr and arrow-rs write the LZ4 codec with Hadoop's framing (pyarrow, polars and
/// duckdb write LZ4_RAW, checked by scripts/interop/predictions_writers.py).
#[test]
fn predictions_in_hadoop_framed_lz4_score_as_the_original() {
    use arrow_array::RecordBatchReader;
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::arrow::ArrowWriter;
    use parquet::basic::Compression;
    use parquet::file::properties::WriterProperties;
    let (tmp, built) = shared_release();
    let original = tmp.path().join("lz4-original.parquet");
    baseline(&BaselineRequest {
        release: &built.dir,
        scheme: Scheme::LeaveOneUserOut,
        seed: None,
        method: Method::UserAgnostic,
        neighbours: 5,
        grace: GRACE,
        out: &original,
        force: true,
    })
    .unwrap();
    let reader = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&original).unwrap())
        .unwrap()
        .build()
        .unwrap();
    let lz4 = tmp.path().join("lz4-hadoop.parquet");
    let props = WriterProperties::builder()
        .set_compression(Compression::LZ4)
        .build();
    let mut writer = ArrowWriter::try_new(
        std::fs::File::create(&lz4).unwrap(),
        reader.schema(),
        Some(props),
    )
    .unwrap();
    for batch in reader {
        writer.write(&batch.unwrap()).unwrap();
    }
    let footer = writer.close().unwrap();
    let codec = footer.row_groups()[0].column(0).compression();
    assert_eq!(codec, Compression::LZ4);
    let (want, got) = (
        evaluate(&request(&built.dir, &original)).unwrap(),
        evaluate(&request(&built.dir, &lz4)).unwrap(),
    );
    assert_eq!(got.mean, want.mean);
    for (a, b) in got.folds.iter().zip(&want.folds) {
        assert_eq!(a.confusion, b.confusion);
    }
}

#[test]
fn compare_tests_methods_fold_by_fold_and_refuses_another_schemes_predictions() {
    use evaluator::compare::{compare, CompareRequest};
    let (tmp, built) = shared_release();
    let made = |scheme: Scheme, method: Method, name: &str| {
        let out = tmp.path().join(name);
        baseline(&BaselineRequest {
            release: &built.dir,
            scheme,
            seed: None,
            method,
            neighbours: 5,
            grace: GRACE,
            out: &out,
            force: true,
        })
        .unwrap();
        out
    };
    let agnostic = made(
        Scheme::LeaveOneUserOut,
        Method::UserAgnostic,
        "cmp-agnostic.parquet",
    );
    let condition = made(
        Scheme::LeaveOneUserOut,
        Method::Condition,
        "cmp-condition.parquet",
    );
    let files = [agnostic.clone(), condition.clone()];
    let report = compare(&CompareRequest {
        release: &built.dir,
        scheme: Scheme::LeaveOneUserOut,
        seed: None,
        predictions: &files,
        threshold: 0.5,
    })
    .unwrap();
    let eval = evaluate(&request(&built.dir, &agnostic)).unwrap();
    let folds: Vec<f64> = eval.folds.iter().map(|f| f.nmcc).collect();
    assert_eq!(report.methods[0].folds, folds);
    assert_eq!(
        report.methods[0].users.map(|u| u.n),
        None,
        "one test user per fold"
    );
    let pair = &report.pairs[0];
    assert_eq!((pair.n, pair.t_test.df), (11, 10.0));
    assert!(pair.t_test.p > 0.0 && pair.t_test.p <= 1.0);

    let other = made(
        Scheme::HeldOutParticipant,
        Method::Condition,
        "cmp-hop.parquet",
    );
    let mixed = [agnostic, other];
    let e = compare(&CompareRequest {
        release: &built.dir,
        scheme: Scheme::LeaveOneUserOut,
        seed: None,
        predictions: &mixed,
        threshold: 0.5,
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("for scheme held-out-participant, not leave-one-user-out"),
        "{e}"
    );
    let one = [condition];
    let e = compare(&CompareRequest {
        release: &built.dir,
        scheme: Scheme::LeaveOneUserOut,
        seed: None,
        predictions: &one,
        threshold: 0.5,
    })
    .unwrap_err();
    assert!(matches!(e, release_views::ResearchError::Usage(_)), "{e}");
}

#[test]
fn score_knn_votes_with_the_users_nearest_in_sigma() {
    let (tmp, built) = shared_release();
    let run = |method, neighbours, name: &str| {
        let out = tmp.path().join(name);
        baseline(&BaselineRequest {
            release: &built.dir,
            scheme: Scheme::LeaveOneUserOut,
            seed: None,
            method,
            neighbours,
            grace: GRACE,
            out: &out,
            force: true,
        })
        .unwrap()
    };
    // Every other user is a neighbour: the vote of all the fold's training users.
    let all = run(Method::ScoreKnn, 10_000, "knn-all.parquet");
    let agnostic = run(Method::UserAgnostic, 5, "knn-agnostic.parquet");
    assert_eq!(all.report.mean, agnostic.report.mean);
    for (a, b) in all.report.folds.iter().zip(&agnostic.report.folds) {
        assert_eq!(a.confusion, b.confusion);
    }
    // The nearest user alone: scored as eval scores the file, and the same bytes again.
    let one = run(Method::ScoreKnn, 1, "knn-1.parquet");
    let scored = evaluate(&request(&built.dir, &one.out)).unwrap();
    assert_eq!(scored.mean, one.report.mean);
    assert_ne!(one.report.mean, agnostic.report.mean);
    let bytes = std::fs::read(&one.out).unwrap();
    run(Method::ScoreKnn, 1, "knn-1.parquet");
    assert_eq!(std::fs::read(&one.out).unwrap(), bytes, "deterministic");
    let e = baseline(&BaselineRequest {
        release: &built.dir,
        scheme: Scheme::LeaveOneUserOut,
        seed: None,
        method: Method::ScoreKnn,
        neighbours: 0,
        grace: GRACE,
        out: &tmp.path().join("knn-0.parquet"),
        force: true,
    })
    .err()
    .unwrap();
    assert!(matches!(e, release_views::ResearchError::Usage(_)), "{e}");
}

#[test]
fn grace_writes_the_same_probabilities_on_one_thread_or_many_and_eval_scores_them() {
    let (tmp, built) = shared_release();
    let run = |name: &str| {
        let out = tmp.path().join(name);
        let made = baseline(&BaselineRequest {
            release: &built.dir,
            scheme: Scheme::HeldOutParticipant,
            seed: None,
            method: Method::Grace,
            neighbours: 5,
            grace: GRACE,
            out: &out,
            force: true,
        })
        .unwrap();
        (out, made)
    };
    let (many, made) = run("grace-many.parquet");
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (one, _) = one_thread.install(|| run("grace-one.parquet"));
    assert_eq!(std::fs::read(&many).unwrap(), std::fs::read(&one).unwrap());
    let scored = evaluate(&EvalRequest {
        scheme: Scheme::HeldOutParticipant,
        ..request(&built.dir, &many)
    })
    .unwrap();
    assert!(scored.warnings.is_empty(), "{:?}", scored.warnings);
    assert_eq!(scored.mean, made.report.mean);
    let schema = common::read::parquet_schema(&many);
    assert!(schema.field_with_name("probability").is_ok());
    assert_eq!(schema.metadata()["datagrace.baseline"], "grace");
}

/// What pandas makes of a file datagrace wrote: every integer key read back as float64,
/// null as NaN (`pd.read_parquet(...).to_parquet(...)` without nullable dtypes). Integral
/// values are accepted as the integers they were; a fraction is refused with its row and
/// what to do.
#[test]
fn integer_keys_that_pandas_turned_into_floats_score_as_the_original() {
    use arrow_array::cast::AsArray;
    use arrow_array::{Array, ArrayRef, Float64Array, RecordBatch, RecordBatchReader};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::arrow::ArrowWriter;
    use std::sync::Arc;
    let (tmp, built) = shared_release();
    let original = tmp.path().join("pandas-original.parquet");
    baseline(&BaselineRequest {
        release: &built.dir,
        scheme: Scheme::LeaveOneUserOut,
        seed: None,
        method: Method::Condition,
        neighbours: 5,
        grace: GRACE,
        out: &original,
        force: true,
    })
    .unwrap();
    let as_pandas_floats = |out: &Path, poison_row: Option<usize>| {
        let reader =
            ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&original).unwrap())
                .unwrap()
                .build()
                .unwrap();
        let schema = reader.schema();
        let floated = |name: &str| ["seed", "fold", "grid_id"].contains(&name);
        let fields: Vec<_> = schema
            .fields()
            .iter()
            .map(|f| match floated(f.name()) {
                true => Arc::new(arrow_schema::Field::new(
                    f.name(),
                    arrow_schema::DataType::Float64,
                    true,
                )),
                false => f.clone(),
            })
            .collect();
        let new_schema = Arc::new(arrow_schema::Schema::new_with_metadata(
            fields,
            schema.metadata().clone(),
        ));
        let mut writer = ArrowWriter::try_new(
            std::fs::File::create(out).unwrap(),
            new_schema.clone(),
            None,
        )
        .unwrap();
        let mut row = 0;
        for batch in reader {
            let batch = batch.unwrap();
            let columns: Vec<ArrayRef> = schema
                .fields()
                .iter()
                .zip(batch.columns())
                .map(|(f, c)| {
                    if !floated(f.name()) {
                        return c.clone();
                    }
                    let ints = c.as_primitive::<arrow_array::types::UInt32Type>();
                    let values = (0..ints.len()).map(|i| {
                        let poisoned = f.name() == "grid_id" && poison_row == Some(row + i);
                        let value = f64::from(ints.value(i));
                        match (ints.is_valid(i), poisoned) {
                            (_, true) => value + 0.5,
                            (true, false) => value,
                            (false, false) => f64::NAN,
                        }
                    });
                    Arc::new(Float64Array::from_iter_values(values)) as ArrayRef
                })
                .collect();
            row += batch.num_rows();
            writer
                .write(&RecordBatch::try_new(new_schema.clone(), columns).unwrap())
                .unwrap();
        }
        writer.close().unwrap();
    };
    let floats = tmp.path().join("pandas-floats.parquet");
    as_pandas_floats(&floats, None);
    let (want, got) = (
        evaluate(&request(&built.dir, &original)).unwrap(),
        evaluate(&request(&built.dir, &floats)).unwrap(),
    );
    assert_eq!(got.mean, want.mean);
    for (a, b) in got.folds.iter().zip(&want.folds) {
        assert_eq!(a.confusion, b.confusion);
    }
    let half = tmp.path().join("pandas-half.parquet");
    as_pandas_floats(&half, Some(7));
    let e = evaluate(&request(&built.dir, &half))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("row 8, column `grid_id`") && e.contains("is not a whole number"),
        "{e}"
    );
    assert!(e.contains(".astype(\"Int64\")"), "{e}");
}
