//! How well marker QC finds the defects synth injects, scored against truth/defects.csv:
//! every gap and dropped frame exactly, nearly every swap and slippage, and no swap or
//! slippage that was not injected.

use ingest::qc::{check_take, Finding, QcCheck};
use ingest::study::Study;
use std::collections::BTreeMap;
use synth::{synthesize, SynthOptions};
use takes::read_motive_csv;

struct Injected {
    kind: String,
    marker: String,
    first: i64,
    last: i64,
}

fn overlaps(f: &Finding, d: &Injected) -> bool {
    f.first_frame.unwrap() <= d.last && f.last_frame.unwrap() >= d.first
}

#[test]
fn qc_detects_the_injected_defects() {
    let tmp = tempfile::tempdir().unwrap();
    let options = SynthOptions {
        participants: 6,
        seconds: 20.0,
        seed: 11,
        ..SynthOptions::default()
    };
    let summary = synthesize(&options, &tmp.path().join("raw")).unwrap();
    let study = Study::load(&summary.out.join("study.toml")).unwrap();
    let mut injected: BTreeMap<String, Vec<Injected>> = BTreeMap::new();
    for row in csv::Reader::from_path(summary.out.join("truth/defects.csv"))
        .unwrap()
        .records()
    {
        let r = row.unwrap();
        injected
            .entry(r[0].to_string())
            .or_default()
            .push(Injected {
                kind: r[1].to_string(),
                marker: r[2].to_string(),
                first: r[3].parse().unwrap(),
                last: r[4].parse().unwrap(),
            });
    }
    // kind → (injected, detected); plus swap findings that match nothing injected.
    let mut score: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    let (mut false_swaps, mut false_slips) = (0, 0);
    for (take_file, defects) in &injected {
        let take = read_motive_csv(&summary.out.join(take_file)).unwrap();
        let qc = check_take(&take, &study);
        let of = |check: QcCheck| qc.findings.iter().filter(move |f| f.check == check);
        for d in defects {
            let found = match d.kind.as_str() {
                // Found exactly: every frame of the injected gap lies in a reported gap
                // of that marker or was dropped from the file (a dropped frame splits or
                // trims a gap), and no reported gap reaches past it.
                "gap" => {
                    let dropped = |f: i64| {
                        defects
                            .iter()
                            .any(|o| o.kind == "dropped_frame" && o.first <= f && f <= o.last)
                    };
                    let gaps: Vec<(i64, i64)> = qc
                        .markers
                        .iter()
                        .filter(|m| m.label == d.marker)
                        .flat_map(|m| m.gaps.iter().copied())
                        .filter(|&(a, b)| a <= d.last && b >= d.first)
                        .collect();
                    let covered = (d.first..=d.last)
                        .all(|f| dropped(f) || gaps.iter().any(|&(a, b)| a <= f && f <= b));
                    let within = gaps.iter().all(|&(a, b)| a >= d.first && b <= d.last);
                    covered && within && !gaps.is_empty()
                }
                "dropped_frame" => of(QcCheck::DroppedFrames).any(|f| overlaps(f, d)),
                "swap" => of(QcCheck::Swap)
                    .any(|f| f.marker.as_deref() == Some(d.marker.as_str()) && overlaps(f, d)),
                "slippage" => of(QcCheck::Slippage).any(|f| {
                    f.marker
                        .as_deref()
                        .is_some_and(|pair| pair.split('|').any(|m| m == d.marker))
                        && overlaps(f, d)
                }),
                other => panic!("unknown defect kind {other}"),
            };
            let entry = score.entry(match d.kind.as_str() {
                "gap" => "gap",
                "dropped_frame" => "dropped_frame",
                "swap" => "swap",
                _ => "slippage",
            });
            let e = entry.or_default();
            e.0 += 1;
            e.1 += usize::from(found);
        }
        false_swaps += of(QcCheck::Swap)
            .filter(|f| !defects.iter().any(|d| d.kind == "swap" && overlaps(f, d)))
            .count();
        // A swapped marker also sits far from where its bone expects it.
        false_slips += of(QcCheck::Slippage)
            .filter(|f| {
                !defects
                    .iter()
                    .any(|d| (d.kind == "slippage" || d.kind == "swap") && overlaps(f, d))
            })
            .count();
    }
    for (kind, (n, found)) in &score {
        eprintln!(
            "{kind:<14} injected {n:>4}  detected {found:>4}  ({:.1}%)",
            100.0 * *found as f64 / *n as f64
        );
    }
    eprintln!("swap findings with no injected swap: {false_swaps}; slippage findings with no injected cause: {false_slips}");
    let rate = |kind: &str| {
        let (n, found) = score[kind];
        assert!(n > 0, "the study should inject some {kind}");
        found as f64 / n as f64
    };
    assert_eq!(rate("gap"), 1.0);
    assert_eq!(rate("dropped_frame"), 1.0);
    assert!(rate("swap") >= 0.9, "swap detection {}", rate("swap"));
    assert!(
        rate("slippage") >= 0.8,
        "slippage detection {}",
        rate("slippage")
    );
    assert_eq!((false_swaps, false_slips), (0, 0));
}
