//! What a release holds (`info`) and what changed between two (`diff`): nothing for the
//! same study built again, the scores that changed when a sheet is corrected.

use crate::common::{shared_release, small_release};
use release_reader::info::release_info;
use release_reader::read::Release;
use release_reader::splits::Scheme;
use release_views::diff::compare;

#[test]
fn info_and_compare_agree_with_the_build() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, built) = shared_release();
    let info = release_info(&built.dir).unwrap();
    assert_eq!(info.users, 11);
    assert_eq!(info.participants, 3);
    assert_eq!(info.frames, built.frames as u64);
    assert_eq!(info.union_points, built.union_points as u64);
    assert_eq!(info.splits[&Scheme::LeaveOneUserOut], 11);
    assert_eq!(info.splits[&Scheme::Benchmark], 5);
    assert_eq!(info.users_by_condition.values().sum::<u64>(), 11);
    assert_eq!(info.kappa[0].kappa, built.kappa);

    // The same study built again: nothing changed in any table, no label flips.
    let again = small_release(tmp.path(), "1.0.1");
    let diff = compare(
        &Release::open(&built.dir).unwrap(),
        &Release::open(&again.dir).unwrap(),
    )
    .unwrap();
    assert!(diff.grid_comparable);
    assert!(diff
        .tables
        .iter()
        .all(|t| t.added + t.removed + t.changed == 0));
    assert!(diff.label_flips.iter().all(|l| l.flips == 0));
    assert_eq!(diff.label_flips.len(), 11);
    assert!(diff.drift.iter().all(|d| d.old == d.new));
}

#[test]
fn compare_names_the_scores_that_changed() {
    let tmp = tempfile::tempdir().unwrap();
    let first = small_release(tmp.path(), "1.0.0");
    // One live score lowered by a point: a correction.
    let sheet = tmp.path().join("raw/scores/live.csv");
    let text = std::fs::read_to_string(&sheet).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let k = (1..lines.len())
        .find(|&k| lines[k].ends_with(",2") || lines[k].ends_with(",3"))
        .expect("a score above 1");
    let (head, score) = lines[k].rsplit_once(',').unwrap();
    let head = head.to_string();
    let lowered = score.parse::<u8>().unwrap() - 1;
    lines[k] = format!("{head},{lowered}");
    let cells: Vec<&str> = head.split(',').collect();
    let (participant, condition, item) = (cells[0], cells[1], cells[cells.len() - 1]);
    std::fs::write(&sheet, lines.join("\n") + "\n").unwrap();
    let second = small_release(tmp.path(), "1.0.1");

    let (old, new) = (
        Release::open(&first.dir).unwrap(),
        Release::open(&second.dir).unwrap(),
    );
    let diff = compare(&old, &new).unwrap();
    let scores = diff.tables.iter().find(|t| t.table == "scores").unwrap();
    assert_eq!((scores.added, scores.removed, scores.changed), (0, 0, 1));
    let key = format!("changed user_id={participant}-{condition}, rater=live, item_id={item}");
    assert_eq!(scores.examples, [key]);
    assert!(
        diff.to_string().contains("scores: changed user_id="),
        "{diff}"
    );
}
