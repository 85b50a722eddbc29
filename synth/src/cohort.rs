//! Synthetic participants and their sessions: pseudonymous ids, demographics, a
//! randomised condition order per participant, one excluded session, capture times.

use schema::raw::{Handedness, Participant, Session, SessionStatus, Sex};
use schema::rng::Rng;
use schema::{ConditionId, ParticipantId};
use takes::arm::ArmParameters;

/// Why the one excluded session was dropped (DataGRACE lost one participant-condition to
/// a technical error).
pub const EXCLUSION_REASON: &str =
    "technical error: skeleton asset lost its calibration during the take; take discarded";

/// A participant as the generator sees them: what goes in participants.csv plus the
/// hidden traits that shape their motion.
#[derive(Debug, Clone)]
pub struct SynthParticipant {
    pub row: Participant,
    pub index: usize,
    /// How strongly the bands restrict this participant (1 = typical).
    pub band_sensitivity: f64,
}

/// A participant's Plug-in Gait subject parameters (shoulder offset, elbow width, wrist
/// width): 38.5, 70 and 32.6 mm at the body's reference height of 178 cm, scaled with
/// height as the body is, to 0.1 mm as a caliper reads. The body places RSHO, RELB and the
/// wrist bar so that Plug-in Gait with these finds its joints (body.rs).
pub fn arm_measures(height_cm: f64) -> ArmParameters {
    let scale = height_cm / 178.0;
    let mm = |v: f64| (v * scale * 10.0).round() / 10.0;
    ArmParameters {
        shoulder_offset_mm: mm(38.5),
        elbow_width_mm: mm(70.0),
        wrist_width_mm: mm(32.6),
    }
}

/// Writes the participant's arm measures into participants.csv, for takes whose angles
/// come from markers and that do not carry them themselves.
pub fn measure_arm(p: &mut SynthParticipant) {
    let a = arm_measures(p.row.height_cm);
    p.row.shoulder_offset_mm = Some(a.shoulder_offset_mm);
    p.row.elbow_width_mm = Some(a.elbow_width_mm);
    p.row.wrist_width_mm = Some(a.wrist_width_mm);
}

/// A session as planned: its sessions.csv row, when it was captured, and its stream id.
#[derive(Debug, Clone)]
pub struct PlannedSession {
    pub row: Session,
    pub participant: usize,
    pub condition: usize,
    /// Capture date and time of day.
    pub start: CaptureTime,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CaptureTime {
    pub year: u16,
    pub month: u8,
    pub day: u8,
    /// Seconds since midnight, with milliseconds.
    pub millis_of_day: u32,
}

/// Which of every eleven participants are female: DataGRACE's cohort was 3 female and
/// 8 male.
const FEMALE_OF_ELEVEN: [usize; 3] = [1, 4, 8];

pub fn participants(rng: &mut Rng, count: usize) -> Vec<SynthParticipant> {
    (0..count)
        .map(|index| {
            let sex = if FEMALE_OF_ELEVEN.contains(&(index % 11)) {
                Sex::Female
            } else {
                Sex::Male
            };
            let (lo, hi) = match sex {
                Sex::Female => (160.0, 176.0),
                _ => (168.0, 185.0),
            };
            let height_cm = (rng.uniform(lo, hi) * 10.0).round() / 10.0;
            let age = 20 + rng.below(11);
            let age_band = if age < 25 { "20-24" } else { "25-30" };
            SynthParticipant {
                row: Participant {
                    participant_id: ParticipantId::numbered(index),
                    sex,
                    age_band: age_band.into(),
                    height_cm,
                    handedness: Handedness::Right,
                    shoulder_offset_mm: None,
                    elbow_width_mm: None,
                    wrist_width_mm: None,
                },
                index,
                band_sensitivity: rng.uniform(0.7, 1.3),
            }
        })
        .collect()
}

/// Every participant under every condition, in a random order per participant, with one
/// session (drawn at random) excluded.
pub fn sessions(
    rng: &mut Rng,
    participants: &[SynthParticipant],
    conditions: &[ConditionId],
    take_extension: &str,
) -> Vec<PlannedSession> {
    let total = participants.len() * conditions.len();
    let excluded = rng.below(total);
    let mut planned = Vec::with_capacity(total);
    for p in participants {
        let mut order: Vec<usize> = (0..conditions.len()).collect();
        rng.shuffle(&mut order);
        let day_start_ms = (9 * 3600 + 30 * 60 + (p.index % 3) as u32 * 7200) * 1000;
        for (slot, &c) in order.iter().enumerate() {
            let is_excluded = p.index * conditions.len() + c == excluded;
            let id = &p.row.participant_id;
            let condition_id = conditions[c].clone();
            let take_file = if is_excluded {
                String::new()
            } else {
                format!(
                    "{}/{}",
                    schema::raw::TAKES_DIR,
                    take_file_name(id, &condition_id, take_extension)
                )
            };
            planned.push(PlannedSession {
                row: Session {
                    participant_id: id.clone(),
                    condition_id,
                    order: slot as u32 + 1,
                    take_file,
                    status: if is_excluded {
                        SessionStatus::Excluded
                    } else {
                        SessionStatus::Ok
                    },
                    reason: if is_excluded {
                        EXCLUSION_REASON.into()
                    } else {
                        String::new()
                    },
                    duplicate_of: String::new(),
                },
                participant: p.index,
                condition: c,
                start: capture_day(p.index)
                    .at(day_start_ms + slot as u32 * 25 * 60_000 + rng.below(300_000) as u32),
            });
        }
    }
    planned
}

pub fn take_file_name(
    participant: &ParticipantId,
    condition: &ConditionId,
    extension: &str,
) -> String {
    format!("{participant}_{condition}.{extension}")
}

/// Participants come in on successive weekdays from Monday 4 March 2024.
fn capture_day(participant: usize) -> CaptureTime {
    let weekday_offset = participant / 5 * 7 + participant % 5;
    let mut day = 4 + weekday_offset as u32;
    let mut month = 3u8;
    let days_in = |m: u8| if m == 4 || m == 6 { 30 } else { 31 };
    while day > days_in(month) {
        day -= days_in(month);
        month += 1;
    }
    CaptureTime {
        year: 2024,
        month,
        day: day as u8,
        millis_of_day: 0,
    }
}

impl CaptureTime {
    fn at(self, millis_of_day: u32) -> CaptureTime {
        CaptureTime {
            millis_of_day,
            ..self
        }
    }

    /// Motive's localised form, `2024-04-17 01.15.47.407 PM`; `with_millis` false gives
    /// the take-name form `2024-04-17 01.15.47 PM`.
    pub fn motive(self, with_millis: bool) -> String {
        let secs = self.millis_of_day / 1000;
        let (h, m, s) = (secs / 3600, secs / 60 % 60, secs % 60);
        let (h12, meridiem) = match h {
            0 => (12, "AM"),
            1..=11 => (h, "AM"),
            12 => (12, "PM"),
            _ => (h - 12, "PM"),
        };
        let date = format!("{:04}-{:02}-{:02}", self.year, self.month, self.day);
        if with_millis {
            let ms = self.millis_of_day % 1000;
            format!("{date} {h12:02}.{m:02}.{s:02}.{ms:03} {meridiem}")
        } else {
            format!("{date} {h12:02}.{m:02}.{s:02} {meridiem}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn conditions() -> Vec<ConditionId> {
        (1..=4).map(|i| ConditionId(format!("C{i}"))).collect()
    }

    #[test]
    fn eleven_participants_give_44_sessions_with_one_excluded() {
        let mut rng = Rng::new(0);
        let people = participants(&mut rng, 11);
        let planned = sessions(&mut rng, &people, &conditions(), "csv");
        assert_eq!(planned.len(), 44);
        let excluded: Vec<_> = planned
            .iter()
            .filter(|s| s.row.status == SessionStatus::Excluded)
            .collect();
        assert_eq!(excluded.len(), 1);
        assert_eq!(excluded[0].row.reason, EXCLUSION_REASON);
        assert!(excluded[0].row.take_file.is_empty());
        for p in &people {
            let mut orders: Vec<u32> = planned
                .iter()
                .filter(|s| s.participant == p.index)
                .map(|s| s.row.order)
                .collect();
            orders.sort();
            assert_eq!(orders, [1, 2, 3, 4]);
            assert!((160.0..=185.0).contains(&p.row.height_cm));
        }
        let female = people.iter().filter(|p| p.row.sex == Sex::Female).count();
        assert_eq!(
            (female, people.len() - female),
            (3, 8),
            "the paper's cohort"
        );
        for p in &people {
            assert!(["20-24", "25-30"].contains(&p.row.age_band.as_str()));
        }
    }

    #[test]
    fn capture_times_read_as_motive_writes_them() {
        let t = CaptureTime {
            year: 2024,
            month: 4,
            day: 17,
            millis_of_day: (13 * 3600 + 15 * 60 + 47) * 1000 + 407,
        };
        assert_eq!(t.motive(true), "2024-04-17 01.15.47.407 PM");
        assert_eq!(t.motive(false), "2024-04-17 01.15.47 PM");
        assert_eq!(capture_day(5).day, 11);
    }
}
