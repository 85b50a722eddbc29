//! Train/test splits of a release's users (docs/design.md §8), built once per release; their types
//! and leakage proof are [`release_reader::splits`], which `verify` runs too.

pub use release_reader::splits::{
    conditions, leakage_problems, participants, Assignment, Role, Scheme, SEEDS,
};
use schema::rng::Rng;
use schema::{ParticipantId, UserId};
use std::collections::BTreeSet;

/// Every scheme's folds over `users` (the release's users, in release order).
/// `holdout` is the number of whole participants the benchmark split holds out.
pub fn build_splits(users: &[UserId], holdout: usize) -> Vec<Assignment> {
    let mut out = Vec::new();
    let mut push_folds = |scheme: Scheme, seed: Option<u32>, folds: Vec<Vec<(&UserId, Role)>>| {
        for (fold, members) in folds.into_iter().enumerate() {
            out.extend(members.into_iter().map(|(user, role)| Assignment {
                scheme,
                seed,
                fold: fold as u32,
                user: user.clone(),
                role,
            }));
        }
    };
    let split_by = |test: &dyn Fn(&UserId) -> bool, within: &dyn Fn(&UserId) -> bool| {
        users
            .iter()
            .filter(|u| within(u))
            .map(|u| (u, if test(u) { Role::Test } else { Role::Train }))
            .collect::<Vec<_>>()
    };
    let everyone = |_: &UserId| true;
    push_folds(
        Scheme::LeaveOneUserOut,
        None,
        users
            .iter()
            .map(|t| split_by(&|u| u == t, &everyone))
            .collect(),
    );
    push_folds(
        Scheme::HeldOutParticipant,
        None,
        participants(users)
            .iter()
            .map(|p| split_by(&|u| &u.participant == p, &everyone))
            .collect(),
    );
    push_folds(
        Scheme::HeldOutCondition,
        None,
        conditions(users)
            .iter()
            .map(|c| split_by(&|u| &u.condition == c, &everyone))
            .collect(),
    );
    let mut within = Vec::new();
    for c in conditions(users) {
        for t in users.iter().filter(|u| u.condition == c) {
            within.push(split_by(&|u| u == t, &|u| u.condition == c));
        }
    }
    push_folds(Scheme::WithinCondition, None, within);
    for (seed, held) in SEEDS.into_iter().zip(benchmark_holdouts(users, holdout)) {
        push_folds(
            Scheme::Benchmark,
            Some(seed),
            vec![split_by(&|u| held.contains(&u.participant), &everyone)],
        );
    }
    out
}

/// The benchmark's held-out participants, per seed of [`SEEDS`]: one seeded order of the
/// participants, those with a user in every condition first, dealt out `holdout` at a time
/// and round again when it runs out. So no participant is held out twice while there are
/// participants enough (`SEEDS.len() × holdout`), holdout counts never differ by more than
/// one, and every condition loses the same number of users whenever enough participants
/// are complete.
fn benchmark_holdouts(users: &[UserId], holdout: usize) -> Vec<BTreeSet<ParticipantId>> {
    let all_conditions = conditions(users).len();
    let mut order = participants(users);
    Rng::new(0).fork(BENCHMARK_STREAM).shuffle(&mut order);
    let complete =
        |p: &ParticipantId| users.iter().filter(|u| &u.participant == p).count() == all_conditions;
    order.sort_by_key(|p| !complete(p));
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
        // 43² + 11·43 + 4·43 + (3·11² + 10²) + 5·43
        assert_eq!(splits.len(), 1849 + 473 + 172 + 463 + 215);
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
                .filter(|a| {
                    a.scheme == Scheme::Benchmark && a.seed == Some(seed) && a.role == Role::Test
                })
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
        let seed0: BTreeMap<UserId, Role> = splits
            .iter()
            .filter(|a| a.scheme == Scheme::Benchmark && a.seed == Some(0))
            .map(|a| (a.user.clone(), a.role))
            .collect();
        for a in splits
            .iter_mut()
            .filter(|a| a.scheme == Scheme::Benchmark && a.seed == Some(1))
        {
            a.role = seed0[&a.user];
        }
        let problems = leakage_problems(&users, &splits);
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert!(
            problems[0].contains("held out in 2 seeds while") && problems[0].contains("in 0;"),
            "{}",
            problems[0]
        );
    }

    #[test]
    fn a_user_on_both_sides_is_leakage() {
        let users = datagrace_users();
        let mut splits = build_splits(&users, 2);
        let row = splits
            .iter()
            .position(|a| a.scheme == Scheme::LeaveOneUserOut && a.role == Role::Train)
            .unwrap();
        let mut copy = splits[row].clone();
        copy.role = Role::Test;
        splits.push(copy);
        let problems = leakage_problems(&users, &splits);
        assert!(
            problems
                .iter()
                .any(|p| p.contains("in both train and test")),
            "{problems:?}"
        );
    }

    #[test]
    fn a_participant_split_across_sides_is_leakage() {
        let users = datagrace_users();
        let mut splits = build_splits(&users, 2);
        let a = splits
            .iter_mut()
            .find(|a| a.scheme == Scheme::HeldOutParticipant && a.role == Role::Test)
            .unwrap();
        a.role = Role::Train;
        let problems = leakage_problems(&users, &splits);
        assert!(
            problems
                .iter()
                .any(|p| p.starts_with("held-out-participant fold 0: participants in both")),
            "{problems:?}"
        );
        assert!(
            problems.iter().any(|p| p.contains("is tested 0 times")),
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
        assert!(problems
            .iter()
            .any(|p| p.contains("held-out-condition fold 0: users in neither")));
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
