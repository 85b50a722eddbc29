//! Train/test splits of a release's users (docs/design.md §8), built once per release; their types
//! and leakage proof are [`release_reader::splits`], which `verify` runs too.

pub use release_reader::splits::{
    conditions, leakage_problems, participants, train_users, Assignment, Pool, Role, Scheme, SEEDS,
};
use schema::rng::Rng;
use schema::{ParticipantId, UserId};
use std::collections::{BTreeMap, BTreeSet};

/// Every scheme's folds over `users` (the release's users, in release order): each fold's
/// test users, in release order. Grows as users × log(users).
pub fn build_splits(users: &[UserId], holdout: usize) -> Vec<Assignment> {
    let mut out = Vec::new();
    let mut push_folds = |scheme: Scheme, seed: Option<u32>, folds: Vec<Vec<&UserId>>| {
        for (fold, tested) in folds.into_iter().enumerate() {
            out.extend(tested.into_iter().map(|user| Assignment {
                scheme,
                seed,
                fold: fold as u32,
                user: user.clone(),
            }));
        }
    };
    push_folds(
        Scheme::LeaveOneUserOut,
        None,
        users.iter().map(|u| vec![u]).collect(),
    );
    push_folds(
        Scheme::HeldOutParticipant,
        None,
        group_by(users, |u| &u.participant).into_values().collect(),
    );
    let by_condition = group_by(users, |u| &u.condition);
    push_folds(
        Scheme::HeldOutCondition,
        None,
        by_condition.values().cloned().collect(),
    );
    push_folds(
        Scheme::WithinCondition,
        None,
        by_condition.values().flatten().map(|u| vec![*u]).collect(),
    );
    for (seed, held) in SEEDS.into_iter().zip(benchmark_holdouts(users, holdout)) {
        push_folds(
            Scheme::Benchmark,
            Some(seed),
            vec![users
                .iter()
                .filter(|u| held.contains(&u.participant))
                .collect()],
        );
    }
    out
}

/// `users` grouped by `key`, keys sorted, users in their order.
/// Why `users` are too few for one of the schemes: a fold of it would test every user
/// it could train on (one user in all, one participant, one condition, or a condition
/// with one user for within-condition). `None` when every scheme has training users.
pub fn too_few_users(users: &[UserId]) -> Option<String> {
    let participants = group_by(users, |u| &u.participant);
    let conditions = group_by(users, |u| &u.condition);
    let scheme = |s: Scheme| s.name();
    if users.len() < 2 {
        return Some(format!(
            "too few users for {}: the release has {} user(s); each fold trains on the others",
            scheme(Scheme::LeaveOneUserOut),
            users.len()
        ));
    }
    if participants.len() < 2 {
        return Some(format!(
            "too few users for {}: every user is one participant's; a fold holding that \
             participant out trains on nobody",
            scheme(Scheme::HeldOutParticipant)
        ));
    }
    if conditions.len() < 2 {
        return Some(format!(
            "too few users for {}: every user is of one condition; a fold holding it out \
             trains on nobody",
            scheme(Scheme::HeldOutCondition)
        ));
    }
    let alone: Vec<String> = conditions
        .iter()
        .filter(|(_, of)| of.len() == 1)
        .map(|(c, of)| format!("{c} (only {})", of[0]))
        .collect();
    (!alone.is_empty()).then(|| {
        format!(
            "too few users for {}: condition {} has one user, whose fold would train on \
             nobody; add sessions of that condition, or exclude its session (sessions.csv \
             `status`)",
            scheme(Scheme::WithinCondition),
            alone.join(", ")
        )
    })
}

fn group_by<'a, K: Ord>(
    users: &'a [UserId],
    key: impl Fn(&'a UserId) -> K,
) -> BTreeMap<K, Vec<&'a UserId>> {
    let mut groups: BTreeMap<K, Vec<&UserId>> = BTreeMap::new();
    for u in users {
        groups.entry(key(u)).or_default().push(u);
    }
    groups
}

/// The benchmark's held-out participants, per seed of [`SEEDS`]: one seeded order of the
/// participants, those with a user in every condition first, dealt out `holdout` at a time
/// and round again when it runs out. So no participant is held out twice while there are
/// participants enough (`SEEDS.len() × holdout`), holdout counts never differ by more than
/// one, and every condition loses the same number of users whenever enough participants
/// are complete.
fn benchmark_holdouts(users: &[UserId], holdout: usize) -> Vec<BTreeSet<ParticipantId>> {
    let all_conditions = conditions(users).len();
    let per_participant = group_by(users, |u| &u.participant);
    let mut order = participants(users);
    Rng::new(0).fork(BENCHMARK_STREAM).shuffle(&mut order);
    order.sort_by_key(|p| per_participant[p].len() != all_conditions);
    let holdout = holdout.min(order.len());
    (0..SEEDS.len())
        .map(|s| {
            (0..holdout)
                .map(|k| order[(s * holdout + k) % order.len()].clone())
                .collect()
        })
        .collect()
}

/// The benchmark's random stream, apart from any other use of the seed.
const BENCHMARK_STREAM: u64 = 0xB3_4C_A1;

#[cfg(test)]
mod tests {
    use super::*;
    use schema::ConditionId;
    use std::collections::BTreeMap;

    /// 11 participants × 4 conditions with P03-C2 excluded: the DataGRACE shape.
    fn datagrace_users() -> Vec<UserId> {
        let mut users = Vec::new();
        for p in 1..=11 {
            for c in 1..=4 {
                if (p, c) != (3, 2) {
                    users.push(UserId {
                        participant: ParticipantId(format!("P{p:02}")),
                        condition: ConditionId(format!("C{c}")),
                    });
                }
            }
        }
        users
    }

    fn folds(splits: &[Assignment], scheme: Scheme) -> BTreeSet<(Option<u32>, u32)> {
        splits
            .iter()
            .filter(|a| a.scheme == scheme)
            .map(|a| (a.seed, a.fold))
            .collect()
    }

    #[test]
    fn each_scheme_has_the_papers_fold_count() {
        let users = datagrace_users();
        let splits = build_splits(&users, 2);
        assert_eq!(users.len(), 43);
        assert_eq!(folds(&splits, Scheme::LeaveOneUserOut).len(), 43);
        assert_eq!(folds(&splits, Scheme::HeldOutParticipant).len(), 11);
        assert_eq!(folds(&splits, Scheme::HeldOutCondition).len(), 4);
        assert_eq!(folds(&splits, Scheme::WithinCondition).len(), 43);
        assert_eq!(folds(&splits, Scheme::Benchmark).len(), 5);
        // One row per test user: 43 per scheme that tests each user once, and five seeds
        // of two complete participants × four conditions.
        assert_eq!(splits.len(), 4 * 43 + 5 * 8);
        assert_eq!(leakage_problems(&users, &splits), Vec::<String>::new());
    }

    #[test]
    fn the_benchmark_holds_out_whole_complete_participants_per_seed() {
        let users = datagrace_users();
        let splits = build_splits(&users, 2);
        let mut holdouts = BTreeSet::new();
        for seed in SEEDS {
            let test: Vec<&UserId> = splits
                .iter()
                .filter(|a| a.scheme == Scheme::Benchmark && a.seed == Some(seed))
                .map(|a| &a.user)
                .collect();
            assert_eq!(test.len(), 8, "two participants × four conditions");
            let per_condition = conditions(&users)
                .iter()
                .map(|c| test.iter().filter(|u| &u.condition == c).count())
                .collect::<Vec<_>>();
            assert_eq!(per_condition, [2, 2, 2, 2]);
            assert!(test.iter().all(|u| u.participant.0 != "P03"));
            holdouts.insert(participants(&test.into_iter().cloned().collect::<Vec<_>>()));
        }
        let held: Vec<&ParticipantId> = holdouts.iter().flatten().collect();
        let distinct: BTreeSet<&ParticipantId> = held.iter().copied().collect();
        assert_eq!(
            (held.len(), distinct.len()),
            (10, 10),
            "no participant held out twice"
        );
        assert_eq!(
            build_splits(&users, 2),
            splits,
            "the draw is fixed per seed"
        );
    }

    #[test]
    fn a_small_study_spreads_its_holdouts_evenly_over_the_seeds() {
        // 3 participants × 2 conditions, one held out per seed: 5 holdouts over 3
        // participants are 2, 2 and 1.
        let users: Vec<UserId> = ["P01", "P02", "P03"]
            .iter()
            .flat_map(|p| {
                ["C1", "C2"].map(|c| UserId {
                    participant: ParticipantId(p.to_string()),
                    condition: ConditionId(c.to_string()),
                })
            })
            .collect();
        let mut counts: Vec<usize> = benchmark_holdouts(&users, 1)
            .iter()
            .flatten()
            .fold(
                BTreeMap::new(),
                |mut n: BTreeMap<&ParticipantId, usize>, p| {
                    *n.entry(p).or_default() += 1;
                    n
                },
            )
            .into_values()
            .collect();
        counts.sort();
        assert_eq!(counts, [1, 2, 2]);
        assert_eq!(
            leakage_problems(&users, &build_splits(&users, 1)),
            Vec::<String>::new()
        );
    }

    #[test]
    fn seeds_that_hold_out_a_participant_twice_while_another_never_fail_the_proof() {
        let users = datagrace_users();
        let mut splits = build_splits(&users, 2);
        // Seed 1 made a copy of seed 0's draw.
        let seed0: Vec<Assignment> = splits
            .iter()
            .filter(|a| a.scheme == Scheme::Benchmark && a.seed == Some(0))
            .cloned()
            .collect();
        splits.retain(|a| !(a.scheme == Scheme::Benchmark && a.seed == Some(1)));
        splits.extend(seed0.into_iter().map(|a| Assignment { seed: Some(1), ..a }));
        let problems = leakage_problems(&users, &splits);
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert!(
            problems[0].contains("held out in 2 seeds while") && problems[0].contains("in 0;"),
            "{}",
            problems[0]
        );
    }

    #[test]
    fn a_leave_one_user_out_fold_that_tests_two_users_is_reported() {
        let users = datagrace_users();
        let mut splits = build_splits(&users, 2);
        let mut second = splits[1].clone();
        second.fold = 0;
        splits.push(second);
        let problems = leakage_problems(&users, &splits);
        assert!(
            problems.contains(&"leave-one-user-out fold 0: tests 2 users, expected one".into()),
            "{problems:?}"
        );
        assert!(
            problems.iter().any(|p| p.contains("is tested 2 times")),
            "{problems:?}"
        );
    }

    #[test]
    fn a_participant_split_across_sides_is_leakage() {
        let users = datagrace_users();
        let mut splits = build_splits(&users, 2);
        let held = splits
            .iter()
            .position(|a| a.scheme == Scheme::HeldOutParticipant)
            .unwrap();
        let trained = splits.remove(held).user;
        let problems = leakage_problems(&users, &splits);
        assert!(
            problems.contains(&format!(
                "held-out-participant fold 0: participants in both train and test: {}",
                trained.participant
            )),
            "{problems:?}"
        );
        assert!(
            problems.iter().any(|p| p.contains("is tested 0 times")),
            "{problems:?}"
        );
    }

    #[test]
    fn a_fold_that_tests_its_whole_pool_trains_on_nothing() {
        let users = datagrace_users();
        let mut splits = build_splits(&users, 2);
        let c1: Vec<Assignment> = splits
            .iter()
            .filter(|a| a.scheme == Scheme::WithinCondition && a.user.condition.0 == "C1")
            .map(|a| Assignment {
                fold: 0,
                ..a.clone()
            })
            .collect();
        splits.retain(|a| !(a.scheme == Scheme::WithinCondition && a.fold == 0));
        splits.extend(c1);
        let problems = leakage_problems(&users, &splits);
        assert!(
            problems.contains(
                &"within-condition fold 0: tests every user of its pool and trains on none"
                    .to_string()
            ),
            "{problems:?}"
        );
    }

    #[test]
    fn a_dropped_or_unknown_user_is_reported() {
        let users = datagrace_users();
        let mut splits = build_splits(&users, 2);
        splits.retain(|a| !(a.scheme == Scheme::HeldOutCondition && a.user == users[0]));
        splits[0].user.participant = ParticipantId("P99".into());
        let problems = leakage_problems(&users, &splits);
        assert!(problems.iter().any(|p| p.contains("P99-C1 is not a user")));
        assert!(
            problems.contains(
                &"held-out-condition fold 0: conditions in both train and test: C1".to_string()
            ),
            "{problems:?}"
        );
    }

    #[test]
    fn train_users_are_the_rest_of_the_pool() {
        let users = datagrace_users();
        let test = [users[0].clone()];
        assert_eq!(
            train_users(Scheme::LeaveOneUserOut, &test, &users).len(),
            42
        );
        let within = train_users(Scheme::WithinCondition, &test, &users);
        assert_eq!(within.len(), 10);
        assert!(within
            .iter()
            .all(|u| u.condition == users[0].condition && **u != users[0]));
    }

    #[test]
    fn a_missing_scheme_is_reported() {
        let users = datagrace_users();
        let mut splits = build_splits(&users, 2);
        splits.retain(|a| a.scheme != Scheme::WithinCondition);
        assert!(leakage_problems(&users, &splits)
            .contains(&"within-condition: 0 folds, expected 43".to_string()));
    }
}
