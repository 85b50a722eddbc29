//! What a researcher does with a release: export a fold in any format (the same values in
//! each), its frames and scores, its takes as MCAP; a damaged release is refused.

use crate::common;

use common::read::{
    arrow_rows, csv_rows, index, jsonl_rows, parquet_rows, parquet_schema, Row, RowIter, Value,
};
use common::shared_release;
use datasets::splits::{Role, Scheme};
use exports::{export, ExportRequest, Format, Layout, View};
use std::collections::BTreeMap;
use std::path::Path;

fn request<'a>(release: &'a Path, out: &'a Path, format: Format) -> ExportRequest<'a> {
    ExportRequest {
        release,
        scheme: Scheme::LeaveOneUserOut,
        fold: 3,
        seed: None,
        role: None,
        view: View::Classification,
        layout: Layout::Wide,
        format,
        out,
        force: false,
    }
}

/// An export read back with its format's own reader, in the column order of `like`, the
/// same rows exported as Parquet (which also types the text formats' cells).
fn read(path: &Path, format: Format, like: &Path) -> RowIter {
    let schema = parquet_schema(like);
    match format {
        Format::Parquet => parquet_rows(path),
        Format::Arrow => arrow_rows(path, &schema),
        Format::Csv => csv_rows(path, &schema),
        Format::Jsonl => jsonl_rows(path, &schema),
        Format::Mcap => unreachable!("MCAP exports are directories of takes"),
    }
}

#[test]
fn a_folds_export_has_users_times_union_rows_per_role() {
    let (tmp, built) = shared_release();
    let union = built.union_points as u64;
    for (role, users) in [(None, 11), (Some(Role::Train), 10), (Some(Role::Test), 1)] {
        let out = tmp.path().join(format!("fold3-{role:?}.parquet"));
        let mut req = request(&built.dir, &out, Format::Parquet);
        req.role = role;
        let s = export(&req).unwrap();
        assert_eq!(s.rows, users * union, "{role:?}");
        assert_eq!(parquet_rows(&out).count() as u64, users * union);
    }
}

#[test]
fn every_format_holds_the_same_values() {
    let (tmp, built) = shared_release();
    let parquet = tmp.path().join("test-fold.Parquet");
    let formats = [Format::Parquet, Format::Csv, Format::Arrow, Format::Jsonl];
    for format in formats {
        let out = tmp.path().join(format!("test-fold.{format:?}"));
        let mut req = request(&built.dir, &out, format);
        req.role = Some(Role::Test);
        export(&req).unwrap();
    }
    let schema = parquet_schema(&parquet);
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    assert_eq!(&names[..3], ["user_id", "role", "grid_id"]);
    assert_eq!(names.last().unwrap(), &"label");
    assert!(names.contains(&"sigma_arat_01"));
    assert!(names.contains(&"elevation_deg"));
    let mut readers: Vec<RowIter> = formats
        .iter()
        .map(|f| read(&tmp.path().join(format!("test-fold.{f:?}")), *f, &parquet))
        .collect();
    let mut rows = 0;
    while let Some(row) = readers[0].next() {
        for (f, other) in formats.iter().zip(&mut readers).skip(1) {
            assert_eq!(other.next().as_ref(), Some(&row), "{f:?} row {rows}");
        }
        rows += 1;
    }
    assert!(
        readers.iter_mut().all(|r| r.next().is_none()),
        "as many rows"
    );
    assert_eq!(rows, built.union_points);
}

#[test]
fn frames_and_scores_views_hold_the_folds_users() {
    let (tmp, built) = shared_release();
    let out = tmp.path().join("hop-frames.parquet");
    let mut req = request(&built.dir, &out, Format::Parquet);
    req.scheme = Scheme::HeldOutParticipant;
    req.fold = 0;
    req.role = Some(Role::Test);
    req.view = View::Frames;
    let s = export(&req).unwrap();
    let users: Vec<&str> = s.users.iter().map(|(u, _)| u.as_str()).collect();
    assert!(users.iter().all(|u| u.starts_with("P01-")), "{users:?}");
    let role = index(&parquet_schema(&out), "role");
    let test = Value::Text("test".into());
    let roles: Vec<Value> = parquet_rows(&out).map(|r| r[role].clone()).collect();
    assert_eq!(roles.len() as u64, s.rows);
    assert!(roles.iter().all(|r| *r == test));

    let file = std::fs::File::open(&out).unwrap();
    let frames =
        parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
    let schema = frames.schema();
    assert_eq!(schema.metadata()["datagrace.export.view"], "frames");
    assert_eq!(
        schema.field_with_name("time_s").unwrap().metadata()["unit"],
        "s"
    );

    req.view = View::Scores;
    req.force = true;
    let scores = export(&req).unwrap();
    assert!(scores.rows > 0);
}

#[test]
fn a_wrong_fold_or_seed_is_refused_with_the_reason() {
    let (tmp, built) = shared_release();
    let out = tmp.path().join("never.parquet");
    let mut req = request(&built.dir, &out, Format::Parquet);
    req.fold = 11;
    let e = export(&req).unwrap_err().to_string();
    assert!(
        e.contains("leave-one-user-out has no fold 11 (folds 0–10)"),
        "{e}"
    );
    req.fold = 0;
    req.scheme = Scheme::Benchmark;
    assert!(export(&req)
        .unwrap_err()
        .to_string()
        .contains("needs --seed"));
    req.scheme = Scheme::HeldOutCondition;
    req.seed = Some(1);
    assert!(export(&req)
        .unwrap_err()
        .to_string()
        .contains("drop --seed"));
    assert!(!out.exists());
}

#[test]
fn a_normalized_fold_joins_back_to_the_wide_table_and_carries_its_provenance() {
    let (tmp, built) = shared_release();
    let wide_path = tmp.path().join("wide-louo3.parquet");
    export(&request(&built.dir, &wide_path, Format::Parquet)).unwrap();
    let dir = tmp.path().join("louo3");
    let req = ExportRequest {
        layout: Layout::Normalized,
        ..request(&built.dir, &dir, Format::Parquet)
    };
    let s = export(&req).unwrap();
    assert_eq!(s.rows, 11 * built.union_points as u64);
    let mut joined = Joined::read(&dir, &parquet_schema(&wide_path));
    assert_eq!(joined.points.len(), built.union_points);
    let mut rows = 0;
    for wide in parquet_rows(&wide_path) {
        assert_eq!(joined.next().as_ref(), Some(&wide), "row {rows}");
        rows += 1;
    }
    assert!(joined.next().is_none());
    assert_eq!(rows, 11 * built.union_points);
    assert!(std::fs::read_to_string(dir.join("README.md"))
        .unwrap()
        .contains("joined to `users`"));

    // Units, descriptions and where the file comes from, in pyarrow's terms.
    let file = std::fs::File::open(dir.join("labels.parquet")).unwrap();
    let reader =
        parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
    let schema = reader.schema();
    assert_eq!(
        schema.metadata()["datagrace.export.scheme"],
        "leave-one-user-out"
    );
    assert_eq!(schema.metadata()["datagrace.export.fold"], "3");
    assert_eq!(schema.metadata()["datagrace.release_version"], "1.0.0");
    let grid_id = schema.field_with_name("grid_id").unwrap();
    assert!(grid_id.metadata()["description"].contains("Θ_union"));

    // An existing output is refused; --force replaces it.
    let again = export(&req).expect_err("refused").to_string();
    assert!(again.contains("--force"), "{again}");
    export(&ExportRequest { force: true, ..req }).unwrap();
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 4);
}

/// A normalized export joined back, row by row: each label row with its user's row
/// (`users.parquet`) and its point's row (`points.parquet`), as the wide table's columns.
struct Joined {
    labels: RowIter,
    /// Positions of `user_id` and `grid_id` in a label row.
    keys: (usize, usize),
    users: BTreeMap<Value, Row>,
    points: BTreeMap<Value, Row>,
    /// Per wide column: which normalized table holds it, and where.
    plan: Vec<(Source, usize)>,
}

#[derive(Clone, Copy)]
enum Source {
    Label,
    User,
    Point,
}

impl Joined {
    fn read(dir: &Path, wide: &arrow_schema::SchemaRef) -> Joined {
        let schema = |file: &str| parquet_schema(&dir.join(file));
        let by = |file: &str, key: &str| -> BTreeMap<Value, Row> {
            let k = index(&schema(file), key);
            parquet_rows(&dir.join(file))
                .map(|r| (r[k].clone(), r))
                .collect()
        };
        let sources = [
            (Source::Label, schema("labels.parquet")),
            (Source::User, schema("users.parquet")),
            (Source::Point, schema("points.parquet")),
        ];
        let plan = wide
            .fields()
            .iter()
            .map(|f| {
                sources
                    .iter()
                    .find_map(|(s, schema)| Some((*s, schema.index_of(f.name()).ok()?)))
                    .unwrap_or_else(|| panic!("no normalized table has {}", f.name()))
            })
            .collect();
        let labels = &sources[0].1;
        Joined {
            labels: parquet_rows(&dir.join("labels.parquet")),
            keys: (index(labels, "user_id"), index(labels, "grid_id")),
            users: by("users.parquet", "user_id"),
            points: by("points.parquet", "grid_id"),
            plan,
        }
    }
}

impl Iterator for Joined {
    type Item = Row;

    fn next(&mut self) -> Option<Row> {
        let label = self.labels.next()?;
        let user = &self.users[&label[self.keys.0]];
        let point = &self.points[&label[self.keys.1]];
        let row = |s: Source| match s {
            Source::Label => &label,
            Source::User => user,
            Source::Point => point,
        };
        Some(self.plan.iter().map(|(s, c)| row(*s)[*c].clone()).collect())
    }
}

#[test]
fn requests_no_release_could_satisfy_are_usage_errors() {
    let (tmp, built) = shared_release();
    let usage = |req: &ExportRequest| match export(req) {
        Err(release_views::ResearchError::Usage(m)) => m,
        other => panic!("not a usage error: {:?}", other.map(|s| s.out)),
    };
    let file = tmp.path().join("x.parquet");
    let (m, d) = (tmp.path().join("m"), tmp.path().join("d"));
    let scores_as_mcap = ExportRequest {
        view: View::Scores,
        ..request(&built.dir, &m, Format::Mcap)
    };
    assert!(usage(&scores_as_mcap).contains("--view scores cannot be written as MCAP"));
    let csv_named_parquet = request(&built.dir, &file, Format::Csv);
    assert!(usage(&csv_named_parquet).contains("--format csv writes a .csv file"));
    let normalized_csv = ExportRequest {
        layout: Layout::Normalized,
        ..request(&built.dir, &d, Format::Csv)
    };
    assert!(usage(&normalized_csv).contains("written as Parquet"));
    let normalized_into_a_file_name = ExportRequest {
        layout: Layout::Normalized,
        ..request(&built.dir, &file, Format::Parquet)
    };
    assert!(usage(&normalized_into_a_file_name).contains("writes a directory"));
    assert!(!file.exists());
}

#[test]
fn export_refuses_a_damaged_release_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, built) = shared_release();
    let copy = common::damaged_copy(&built.dir, tmp.path(), "labels.parquet", 3);
    let out = tmp.path().join("fold.parquet");
    let e = export(&request(&copy, &out, Format::Parquet))
        .unwrap_err()
        .to_string();
    assert!(e.contains("labels.parquet: SHA-256"), "{e}");
    assert!(e.contains("differs from the manifest"), "{e}");
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(tmp.path()).unwrap().count(),
        1,
        "no temporary file left"
    );
}

#[test]
fn an_mcap_export_has_one_take_per_user_with_angles_arm_and_decision() {
    let (tmp, built) = shared_release();
    let out = tmp.path().join("mcap-test");
    let mut req = request(&built.dir, &out, Format::Mcap);
    req.view = View::Frames;
    req.scheme = Scheme::HeldOutCondition;
    req.fold = 0;
    req.role = Some(Role::Test);
    let s = export(&req).unwrap();
    assert_eq!(s.users.len(), 3, "C1 of three participants");
    let mut messages = 0;
    for (user, _) in &s.users {
        let bytes = std::fs::read(out.join(format!("{user}.mcap"))).unwrap();
        let mut topics = std::collections::BTreeMap::<String, usize>::new();
        let mut decisions = 0;
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            *topics.entry(m.channel.topic.clone()).or_default() += 1;
            if m.channel.topic == "/datagrace/joint_angles" {
                let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                let decision = v
                    .get("from_decision")
                    .expect("every frame has from_decision");
                assert!(decision.is_number() || decision.is_null(), "{decision}");
                decisions += usize::from(decision.is_number());
            }
        }
        let frames = topics["/datagrace/joint_angles"];
        assert!(topics["/datagrace/arm"] <= frames && topics["/datagrace/arm"] > 0);
        assert_eq!(
            decisions, topics["/datagrace/arm"],
            "{user}: a decision exactly where the frame has angles to draw the arm"
        );
        messages += frames;
    }
    assert_eq!(messages as u64, s.rows, "one angles message per frame");
    assert!(export(&req).unwrap_err().to_string().contains("exists"));
}
