//! `datagrace bids RELEASE --out DIR`: the release's recordings as a BIDS 1.9 motion
//! dataset (docs/bids.md). The release is verified first; the dataset is built in a
//! staging directory beside DIR and appears only when complete, and DIR must not hold
//! anything. frames.parquet is streamed: one user's recording is open at a time.

mod motion;

use arrow_array::{Array, RecordBatch, StringArray};
use motion::{channels, channels_tsv, motion_json, write_rows, Channel, Recording};
use release_reader::read::Release;
use release_reader::scan::column;
use release_views::ResearchError;
use schema::output::StagedDir;
use schema::tables::{CONDITION_ID, FORMAT, FRAMES, PARTICIPANT_ID, RATE_HZ, USER_ID};
use schema::Table;
use serde_json::{json, Value};
use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The BIDS task of every recording: exploring the range of motion.
pub const TASK: &str = "rom";
pub const BIDS_VERSION: &str = "1.9.0";

#[derive(Debug)]
pub struct BidsSummary {
    pub out: PathBuf,
    pub subjects: usize,
    pub recordings: usize,
    pub frames: u64,
}

/// One user's take, as takes.parquet describes it.
struct Take {
    participant: String,
    condition: String,
    rate_hz: f64,
    frames: u64,
    format: String,
}

pub fn write_bids(release: &Path, out: &Path) -> Result<BidsSummary, ResearchError> {
    refuse_existing(out)?;
    let release = Release::open_verified(release)?;
    let staging = StagedDir::beside(out)?;
    let summary = write_dataset(&release, staging.path())?;
    staging.publish()?;
    Ok(BidsSummary {
        out: out.to_path_buf(),
        ..summary
    })
}

fn refuse_existing(out: &Path) -> Result<(), ResearchError> {
    if out.exists() && !out.is_dir() {
        return Err(ResearchError::refused(
            out,
            "--out is a file; a BIDS dataset is a directory — give a new directory",
        ));
    }
    let occupied = match std::fs::read_dir(out) {
        Ok(mut entries) => entries.next().is_some(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => false,
        Err(e) => return Err(ResearchError::io(out, e)),
    };
    if occupied {
        return Err(ResearchError::refused(
            out,
            "--out exists and is not empty; a BIDS dataset is never written over another \
             — give a new directory",
        ));
    }
    Ok(())
}

fn write_dataset(release: &Release, dir: &Path) -> Result<BidsSummary, ResearchError> {
    let croissant: Value = read_json(release, "croissant.json")?;
    let mut takes = read_takes(release)?;
    let dofs = release_views::release_schema::ReleaseSchema::read(release)?.dofs;
    write_json(
        &dir.join("dataset_description.json"),
        &description(release, &croissant),
    )?;
    write_participants(release, dir)?;
    write_text(&dir.join("README.md"), &readme(release)?)?;
    write_text(&dir.join("CHANGES"), &changes(&release.changelog))?;
    let side = arm_side(&croissant);
    let channels = channels(&dofs, side);
    let (frames, recorded) = write_recordings(release, dir, &takes, &dofs, &channels)?;
    // A take with no frames has no recording to list.
    takes.retain(|user, _| recorded.contains(user));
    write_scans(dir, &takes)?;
    let subjects: BTreeSet<&str> = takes.values().map(|t| t.participant.as_str()).collect();
    Ok(BidsSummary {
        out: dir.to_path_buf(),
        subjects: subjects.len(),
        recordings: takes.len(),
        frames,
    })
}

fn read_json(release: &Release, name: &str) -> Result<Value, ResearchError> {
    let path = release.dir.join(name);
    let text = std::fs::read_to_string(&path).map_err(|e| ResearchError::io(&path, e))?;
    serde_json::from_str(&text).map_err(|e| ResearchError::refused(&path, e.to_string()))
}

fn read_takes(release: &Release) -> Result<BTreeMap<String, Take>, ResearchError> {
    let table = release.table(Table::Takes)?;
    let mut takes = BTreeMap::new();
    for b in &table.batches {
        let text = |name| column::<StringArray>(&table.path, b, name);
        let (users, participants) = (text(USER_ID)?, text(PARTICIPANT_ID)?);
        let (conditions, formats) = (text(CONDITION_ID)?, text(FORMAT)?);
        let rates = column::<arrow_array::Float64Array>(&table.path, b, RATE_HZ)?;
        let frames = column::<arrow_array::UInt64Array>(&table.path, b, FRAMES)?;
        for i in 0..b.num_rows() {
            takes.insert(
                users.value(i).to_string(),
                Take {
                    participant: bids_label(&table.path, participants.value(i))?,
                    condition: bids_label(&table.path, conditions.value(i))?,
                    rate_hz: rates.value(i),
                    frames: frames.value(i),
                    format: formats.value(i).to_string(),
                },
            );
        }
    }
    Ok(takes)
}

/// A BIDS label is alphanumeric; a release id that is not cannot name a file.
fn bids_label(path: &Path, id: &str) -> Result<String, ResearchError> {
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_alphanumeric()) {
        return Err(ResearchError::refused(
            path,
            format!("id `{id}` is not a BIDS label (letters and digits only)"),
        ));
    }
    Ok(id.to_string())
}

/// The recording's file stem, its entities in the order BIDS 1.9 fixes (task, tracksys,
/// acq): `sub-P01_task-rom_tracksys-optitrack_acq-C2`.
fn stem(t: &Take) -> String {
    format!(
        "sub-{}_task-{TASK}_tracksys-{}_acq-{}",
        t.participant,
        tracking_system(&t.format).0,
        t.condition
    )
}

/// The tracksys label, the TrackingSystemName and the manufacturer of a take format.
fn tracking_system(format: &str) -> (String, String, Option<&'static str>) {
    if format.starts_with("Motive") {
        return (
            "optitrack".into(),
            format!("OptiTrack Motive ({format})"),
            Some("OptiTrack"),
        );
    }
    let label: String = format
        .split_whitespace()
        .next()
        .unwrap_or("mocap")
        .chars()
        .filter(char::is_ascii_alphanumeric)
        .collect::<String>()
        .to_ascii_lowercase();
    let label = if label.is_empty() {
        "mocap".into()
    } else {
        label
    };
    (label, format!("optical motion capture ({format})"), None)
}

/// `Right`, `Left`, or nothing: the arm the release's datasheet facts name.
fn arm_side(croissant: &Value) -> &'static str {
    let collection = croissant["rai:dataCollection"].as_str().unwrap_or("");
    if collection.contains("right arm") {
        "Right"
    } else if collection.contains("left arm") {
        "Left"
    } else {
        ""
    }
}

fn description(release: &Release, croissant: &Value) -> Value {
    let text = |key: &str| croissant[key].as_str().unwrap_or("").to_string();
    let name = croissant["alternateName"]
        .as_str()
        .map_or_else(|| text("name"), str::to_string);
    let licence = text("license");
    let spdx = licence
        .trim_start_matches("https://spdx.org/licenses/")
        .trim_end_matches(".html");
    let authors: Vec<String> = croissant["creator"]
        .as_array()
        .map(|c| {
            c.iter()
                .filter_map(|p| p["name"].as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    let synthetic = release.manifest.synthetic;
    let mut doc = json!({
        "Name": if synthetic { format!("{name} {} (synthetic)", release.manifest.version) }
                else { format!("{name} {}", release.manifest.version) },
        "BIDSVersion": BIDS_VERSION,
        "DatasetType": "raw",
        "License": spdx,
        "Authors": authors,
        "HowToAcknowledge": text("citeAs"),
        "GeneratedBy": [{
            "Name": "datagrace",
            "Version": env!("CARGO_PKG_VERSION"),
            "Description": format!(
                "datagrace bids: release {} {} (manifest SHA-256 {}) as BIDS motion",
                release.manifest.dataset_id,
                release.manifest.version,
                release.identity.manifest_sha256
            ),
        }],
    });
    if synthetic {
        doc["GeneratedBy"][0]["Description"] = json!(format!(
            "{}. {}",
            doc["GeneratedBy"][0]["Description"].as_str().unwrap_or(""),
            text("description")
        ));
    }
    doc
}

/// participants.tsv and .json: the release's participants table, nothing more (its
/// columns are the allow-listed demographics).
fn write_participants(release: &Release, dir: &Path) -> Result<(), ResearchError> {
    let table = release.table(Table::Participants)?;
    let schema = table
        .batches
        .first()
        .map(RecordBatch::schema)
        .ok_or_else(|| ResearchError::refused(&table.path, "no rows"))?;
    let mut tsv = String::new();
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    tsv.push_str(&names.join("\t"));
    tsv.push('\n');
    for b in &table.batches {
        for i in 0..b.num_rows() {
            let cells: Vec<String> = (0..b.num_columns())
                .map(|j| {
                    let cell = tsv_cell(b.column(j).as_ref(), i);
                    if j == 0 {
                        format!("sub-{cell}")
                    } else {
                        cell
                    }
                })
                .collect();
            tsv.push_str(&cells.join("\t"));
            tsv.push('\n');
        }
    }
    let mut sidecar = serde_json::Map::new();
    for f in schema.fields() {
        let meta = f.metadata();
        let mut entry =
            json!({ "Description": meta.get("description").cloned().unwrap_or_default() });
        if let Some(unit) = meta.get("unit").filter(|u| !u.is_empty()) {
            entry["Units"] = json!(unit);
        }
        sidecar.insert(f.name().clone(), entry);
    }
    write_text(&dir.join("participants.tsv"), &tsv)?;
    write_json(&dir.join("participants.json"), &Value::Object(sidecar))
}

fn tsv_cell(array: &dyn Array, i: usize) -> String {
    if array.is_null(i) {
        "n/a".into()
    } else {
        release_reader::scan::cell_text(array, i).replace(['\t', '\n'], " ")
    }
}

/// Each user's frames, in frames.parquet's order, into its `_motion.tsv`; the user's
/// `_channels.tsv` and `_motion.json` beside it. Returns the frames written and the users
/// recorded.
fn write_recordings(
    release: &Release,
    dir: &Path,
    takes: &BTreeMap<String, Take>,
    dofs: &[String],
    channels: &[Channel],
) -> Result<(u64, BTreeSet<String>), ResearchError> {
    let mut columns = vec![USER_ID, "time_s"];
    columns.extend(dofs.iter().map(String::as_str));
    columns.extend(motion::FLAGS);
    let (path, batches) = release.checked_batches(Table::Frames, &columns)?;
    let mut open: Option<(String, BufWriter<std::fs::File>, PathBuf)> = None;
    let mut done = BTreeSet::new();
    let mut frames = 0u64;
    for batch in batches {
        let batch = batch?;
        let users = column::<StringArray>(&path, &batch, USER_ID)?;
        let mut start = 0;
        while start < batch.num_rows() {
            let user = users.value(start);
            let end = (start..batch.num_rows())
                .find(|&i| users.value(i) != user)
                .unwrap_or(batch.num_rows());
            if open.as_ref().is_none_or(|(u, ..)| u != user) {
                if let Some((u, w, p)) = open.take() {
                    finish(w, &p)?;
                    done.insert(u);
                }
                if done.contains(user) {
                    return Err(ResearchError::refused(
                        &path,
                        format!("the frames of {user} are not together: not a datagrace release's frames table"),
                    ));
                }
                open = Some(start_recording(dir, user, takes, channels, &path)?);
            }
            let (_, w, p) = open.as_mut().expect("opened above");
            write_rows(w, &batch.slice(start, end - start), dofs, p)?;
            frames += (end - start) as u64;
            start = end;
        }
    }
    if let Some((u, w, p)) = open {
        finish(w, &p)?;
        done.insert(u);
    }
    Ok((frames, done))
}

fn start_recording(
    dir: &Path,
    user: &str,
    takes: &BTreeMap<String, Take>,
    channels: &[Channel],
    frames: &Path,
) -> Result<(String, BufWriter<std::fs::File>, PathBuf), ResearchError> {
    let take = takes.get(user).ok_or_else(|| {
        ResearchError::refused(frames, format!("user {user} has frames but no take"))
    })?;
    let motion = dir.join(format!("sub-{}", take.participant)).join("motion");
    std::fs::create_dir_all(&motion).map_err(|e| ResearchError::io(&motion, e))?;
    let stem = stem(take);
    let (_, system, manufacturer) = tracking_system(&take.format);
    let recording = Recording {
        task: TASK,
        rate_hz: take.rate_hz,
        frames: take.frames,
        tracking_system: &system,
        manufacturer,
        condition: &take.condition,
        convention: convention(channels),
    };
    write_text(
        &motion.join(format!("{stem}_channels.tsv")),
        &channels_tsv(channels),
    )?;
    write_json(
        &motion.join(format!("{stem}_motion.json")),
        &motion_json(&recording, channels),
    )?;
    let path = motion.join(format!("{stem}_motion.tsv"));
    let file = std::fs::File::create(&path).map_err(|e| ResearchError::io(&path, e))?;
    Ok((
        user.to_string(),
        BufWriter::with_capacity(1 << 20, file),
        path,
    ))
}

/// `isb` when the angles are the ISB columns (they have axes), else the release's own.
fn convention(channels: &[Channel]) -> &'static str {
    let angles = channels.iter().filter(|c| c.kind == "JNTANG");
    if angles.clone().count() == 4 && angles.clone().all(|c| c.component != "n/a") {
        "isb"
    } else {
        "keyvanian"
    }
}

fn finish(mut w: BufWriter<std::fs::File>, path: &Path) -> Result<(), ResearchError> {
    w.flush().map_err(|e| ResearchError::io(path, e))
}

/// `sub-<label>/sub-<label>_scans.tsv`: each subject's recordings, with the release's user
/// and condition.
fn write_scans(dir: &Path, takes: &BTreeMap<String, Take>) -> Result<(), ResearchError> {
    let mut by_subject: BTreeMap<&str, Vec<(&String, &Take)>> = BTreeMap::new();
    for (user, take) in takes {
        by_subject
            .entry(&take.participant)
            .or_default()
            .push((user, take));
    }
    for (subject, recordings) in by_subject {
        let mut tsv = String::from("filename\tuser_id\tcondition_id\n");
        for (user, take) in recordings {
            tsv.push_str(&format!(
                "motion/{}_motion.tsv\t{user}\t{}\n",
                stem(take),
                take.condition
            ));
        }
        let path = dir
            .join(format!("sub-{subject}"))
            .join(format!("sub-{subject}_scans.tsv"));
        write_text(&path, &tsv)?;
    }
    // One data dictionary for every subject's scans.tsv (BIDS inheritance).
    let columns = json!({
        USER_ID: {
            "Description": "the release's user: participant and condition, `P01-C2`"
        },
        "condition_id": {
            "Description": "the mobility condition (resistance-band configuration) of the \
                            recording, as the release's conditions table lists it"
        },
    });
    write_json(&dir.join("scans.json"), &columns)
}

/// The release's README.md (its dataset card) without the Hugging Face front matter,
/// under a line saying what this dataset is.
fn readme(release: &Release) -> Result<String, ResearchError> {
    let path = release.dir.join("README.md");
    let card = std::fs::read_to_string(&path).map_err(|e| ResearchError::io(&path, e))?;
    let body = card
        .strip_prefix("---\n")
        .and_then(|rest| rest.split_once("\n---\n"))
        .map_or(card.as_str(), |(_, body)| body);
    Ok(format!(
        "This is release {} {} of {} as a BIDS {BIDS_VERSION} motion dataset, written by \
         datagrace bids: each user's joint angles per frame, one recording per participant \
         and condition (`acq-<condition>`). The release's own card follows.\n\n{}",
        release.manifest.dataset_id,
        release.manifest.version,
        release.manifest.dataset_id,
        body.trim_start()
    ))
}

/// CHANGES in BIDS form (a version line, then its changes as `  - …` lines) from the
/// release's CHANGELOG.md (`## X.Y.Z — date` headings).
fn changes(changelog: &str) -> String {
    let mut out = String::new();
    for line in changelog.lines() {
        if let Some(heading) = line.strip_prefix("## ") {
            if !out.is_empty() {
                out.push('\n');
            }
            out.push_str(&heading.replace(" — ", " "));
            out.push('\n');
        } else if !out.is_empty() && !line.trim().is_empty() {
            let item = line.trim().trim_start_matches("- ");
            out.push_str(&format!("  - {item}\n"));
        }
    }
    out
}

fn write_text(path: &Path, text: &str) -> Result<(), ResearchError> {
    std::fs::write(path, text).map_err(|e| ResearchError::io(path, e))
}

fn write_json(path: &Path, value: &Value) -> Result<(), ResearchError> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| ResearchError::refused(path, e.to_string()))?;
    write_text(path, &(text + "\n"))
}
