//! Each user's take — frames, angles, usable flags — and fROM model, read from the
//! release's frames and from_models tables.

use crate::release_schema::ReleaseSchema;
use crate::ResearchError;
use arrow_array::{Array, BooleanArray, Float64Array, Int64Array, StringArray};
use from::svm::OneClassSvm;
use release_reader::read::Release;
use release_reader::scan::{column, nullable_column};
use schema::tables::USER_ID;
use schema::Table;
use std::collections::BTreeMap;

/// One user's frames and model, as read from the release.
pub struct UserTake {
    pub user_id: String,
    pub dofs: Vec<String>,
    pub frames: Vec<i64>,
    pub times: Vec<f64>,
    /// Per frame the four angles, `None` when any is missing.
    pub angles: Vec<Option<[f64; 4]>>,
    pub usable: Vec<bool>,
    pub model: OneClassSvm,
}

/// The takes and fROM models of `users`, in that order, from one pass over the release's
/// frames and one over its models; a user the release does not hold is refused.
pub fn read_takes(release: &Release, users: &[&str]) -> Result<Vec<UserTake>, ResearchError> {
    let dofs = ReleaseSchema::read(release)?.dofs;
    let mut takes: BTreeMap<&str, UserTake> = users
        .iter()
        .map(|u| (*u, UserTake::empty(u, &dofs)))
        .collect();
    read_frames(release, &dofs, &mut takes)?;
    read_models(release, &dofs, &mut takes)?;
    users
        .iter()
        .map(|u| {
            let take = takes.remove(u).filter(|t| !t.frames.is_empty());
            take.ok_or_else(|| {
                ResearchError::refused(&release.dir, format!("the release has no user `{u}`"))
            })
        })
        .collect()
}

impl UserTake {
    fn empty(user_id: &str, dofs: &[String]) -> UserTake {
        UserTake {
            user_id: user_id.to_string(),
            dofs: dofs.to_vec(),
            frames: vec![],
            times: vec![],
            angles: vec![],
            usable: vec![],
            model: OneClassSvm::default(),
        }
    }
}

fn read_frames(
    release: &Release,
    dofs: &[String],
    takes: &mut BTreeMap<&str, UserTake>,
) -> Result<(), ResearchError> {
    let mut columns = vec![USER_ID, "frame", "time_s", "usable"];
    columns.extend(dofs.iter().map(String::as_str));
    let (path, batches) = release.checked_batches(Table::Frames, &columns)?;
    for batch in batches {
        let batch = batch?;
        let users = column::<StringArray>(&path, &batch, USER_ID)?;
        let frames = column::<Int64Array>(&path, &batch, "frame")?;
        let times = column::<Float64Array>(&path, &batch, "time_s")?;
        let usable = column::<BooleanArray>(&path, &batch, "usable")?;
        let angles = dofs
            .iter()
            .map(|d| nullable_column::<Float64Array>(&path, &batch, d))
            .collect::<Result<Vec<_>, _>>()?;
        for k in 0..batch.num_rows() {
            let Some(take) = takes.get_mut(users.value(k)) else {
                continue;
            };
            take.frames.push(frames.value(k));
            take.times.push(times.value(k));
            take.usable.push(usable.value(k));
            let all = angles.iter().all(|a| a.is_valid(k));
            take.angles
                .push(all.then(|| std::array::from_fn(|d| angles[d].value(k))));
        }
    }
    Ok(())
}

fn read_models(
    release: &Release,
    dofs: &[String],
    takes: &mut BTreeMap<&str, UserTake>,
) -> Result<(), ResearchError> {
    let mut columns = vec![USER_ID, "alpha", "rho", "gamma", "nu"];
    columns.extend(dofs.iter().map(String::as_str));
    let (path, batches) = release.checked_batches(Table::FromModels, &columns)?;
    for batch in batches {
        let batch = batch?;
        let users = column::<StringArray>(&path, &batch, USER_ID)?;
        let number = |name: &str| column::<Float64Array>(&path, &batch, name);
        let (alpha, rho, gamma, nu) = (
            number("alpha")?,
            number("rho")?,
            number("gamma")?,
            number("nu")?,
        );
        let support = dofs
            .iter()
            .map(|d| number(d))
            .collect::<Result<Vec<_>, _>>()?;
        for k in 0..batch.num_rows() {
            let Some(take) = takes.get_mut(users.value(k)) else {
                continue;
            };
            let model = &mut take.model;
            (model.gamma, model.nu, model.rho) = (gamma.value(k), nu.value(k), rho.value(k));
            model.coef.push(alpha.value(k));
            model
                .support
                .push(std::array::from_fn(|d| support[d].value(k)));
        }
    }
    Ok(())
}
