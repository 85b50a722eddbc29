//! Every user of a raw study fitted: the usable frames of each usable session's take and
//! its one-class SVM, in sessions.csv order (fits run in parallel).

use super::model::training_frames;
use crate::DatasetsError;
use from::svm::{fit, OneClassSvm, Point, SvmParams};
use ingest::RawStudy;
use rayon::prelude::*;
use schema::UserId;

pub struct UserFrom {
    pub user: UserId,
    pub frames: Vec<Point>,
    pub excluded_frames: usize,
    pub model: OneClassSvm,
}

pub fn fit_study(raw: &RawStudy, params: &SvmParams) -> Result<Vec<UserFrom>, DatasetsError> {
    let sessions: Vec<_> = raw.usable_sessions().collect();
    sessions
        .par_iter()
        .map(|s| {
            let path = raw.dir.join(&s.take_file);
            let (_, frames, excluded_frames) = training_frames(&path, &raw.study)?;
            let model = fit(&frames, params).map_err(DatasetsError::svm(&path))?;
            let user = UserId {
                participant: s.participant_id.clone(),
                condition: s.condition_id.clone(),
            };
            Ok(UserFrom {
                user,
                frames,
                excluded_frames,
                model,
            })
        })
        .collect()
}
