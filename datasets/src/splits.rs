//! Train/test splits of a release's users (SPEC §4) and the proof that none leaks: no user
//! (and for participant-level schemes no participant, for the condition-level scheme no
//! condition) on both sides of a fold, and every user tested exactly once where the scheme
//! promises it. The proof runs when a release is built and again in `verify`.

use crate::rng::Rng;
use schema::{ConditionId, ParticipantId, UserId};
use std::collections::{BTreeMap, BTreeSet};

/// Seeds of the schemes that draw at random.
pub const SEEDS: [u32; 5] = [0, 1, 2, 3, 4];

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Scheme {
    LeaveOneUserOut,
    HeldOutParticipant,
    HeldOutCondition,
    WithinCondition,
    Benchmark,
}

impl Scheme {
    pub const ALL: [Scheme; 5] = [
        Scheme::LeaveOneUserOut,
        Scheme::HeldOutParticipant,
        Scheme::HeldOutCondition,
        Scheme::WithinCondition,
        Scheme::Benchmark,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Scheme::LeaveOneUserOut => "leave-one-user-out",
            Scheme::HeldOutParticipant => "held-out-participant",
            Scheme::HeldOutCondition => "held-out-condition",
            Scheme::WithinCondition => "within-condition",
            Scheme::Benchmark => "benchmark",
        }
    }

    pub fn parse(name: &str) -> Option<Scheme> {
        Scheme::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Schemes that draw at random, so a fold is named by seed and number.
    pub fn is_seeded(self) -> bool {
        self == Scheme::Benchmark
    }

    /// Why `seed` cannot name folds of this scheme, if it cannot: a seeded scheme needs
    /// one of [`SEEDS`], the others take none.
    pub fn seed_problem(self, seed: Option<u32>) -> Option<String> {
        match (self.is_seeded(), seed) {
            (true, None) => Some(format!("{} needs --seed (seeds 0–4)", self.name())),
            (true, Some(s)) if !SEEDS.contains(&s) => {
                Some(format!("{} has no seed {s} (seeds 0–4)", self.name()))
            }
            (false, Some(_)) => Some(format!(
                "{} draws no random numbers; drop --seed",
                self.name()
            )),
            _ => None,
        }
    }

    /// Schemes that hold out whole participants: no participant may be on both sides.
    fn participant_level(self) -> bool {
        matches!(self, Scheme::HeldOutParticipant | Scheme::Benchmark)
    }

    /// Schemes whose folds together test every user exactly once.
    fn tests_each_user_once(self) -> bool {
        self != Scheme::Benchmark
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Role {
    Train,
    Test,
}

impl Role {
    pub const ALL: [Role; 2] = [Role::Train, Role::Test];

    pub fn name(self) -> &'static str {
        match self {
            Role::Train => "train",
            Role::Test => "test",
        }
    }

    pub fn parse(name: &str) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.name() == name)
    }
}

/// One row of `splits.parquet`: a user's role in one fold of one scheme.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Assignment {
    pub scheme: Scheme,
    /// The seed, for schemes that draw at random.
    pub seed: Option<u32>,
    pub fold: u32,
    pub user: UserId,
    pub role: Role,
}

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

fn participants(users: &[UserId]) -> Vec<ParticipantId> {
    let set: BTreeSet<_> = users.iter().map(|u| u.participant.clone()).collect();
    set.into_iter().collect()
}

fn conditions(users: &[UserId]) -> Vec<ConditionId> {
    let set: BTreeSet<_> = users.iter().map(|u| u.condition.clone()).collect();
    set.into_iter().collect()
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

/// What is wrong with `splits` as splits of `users`; empty when there is no leakage and
/// every scheme is complete.
pub fn leakage_problems(users: &[UserId], splits: &[Assignment]) -> Vec<String> {
    let mut problems = Vec::new();
    let known: BTreeSet<&UserId> = users.iter().collect();
    let mut folds: Folds = BTreeMap::new();
    for a in splits {
        if !known.contains(&a.user) {
            problems.push(format!(
                "{} fold {}: user {} is not a user of the release",
                a.scheme.name(),
                a.fold,
                a.user
            ));
        }
        folds.entry((a.scheme, a.seed, a.fold)).or_default().push(a);
    }
    for ((scheme, seed, fold), members) in &folds {
        let label = fold_label(*scheme, *seed, *fold);
        problems.extend(fold_problems(&label, *scheme, members, users));
    }
    for scheme in Scheme::ALL {
        problems.extend(scheme_problems(scheme, &folds, users));
    }
    problems
}

fn fold_label(scheme: Scheme, seed: Option<u32>, fold: u32) -> String {
    match seed {
        Some(s) => format!("{} seed {s} fold {fold}", scheme.name()),
        None => format!("{} fold {fold}", scheme.name()),
    }
}

fn side<'a, T: Ord>(
    members: &[&'a Assignment],
    role: Role,
    key: impl Fn(&'a UserId) -> T,
) -> BTreeSet<T> {
    members
        .iter()
        .filter(|a| a.role == role)
        .map(|a| key(&a.user))
        .collect()
}

fn fold_problems(
    label: &str,
    scheme: Scheme,
    members: &[&Assignment],
    users: &[UserId],
) -> Vec<String> {
    let mut problems = Vec::new();
    let mut seen = BTreeSet::new();
    for a in members {
        if !seen.insert(&a.user) {
            problems.push(format!("{label}: user {} is listed twice", a.user));
        }
    }
    let train = side(members, Role::Train, |u| u);
    let test = side(members, Role::Test, |u| u);
    if test.is_empty() || train.is_empty() {
        problems.push(format!("{label}: needs both train and test users"));
    }
    let mut overlap = |what: &str, both: Vec<String>| {
        if !both.is_empty() {
            problems.push(format!(
                "{label}: {what} in both train and test: {}",
                both.join(", ")
            ));
        }
    };
    overlap(
        "users",
        train.intersection(&test).map(|u| u.to_string()).collect(),
    );
    if scheme.participant_level() {
        let (tr, te) = (
            side(members, Role::Train, |u| &u.participant),
            side(members, Role::Test, |u| &u.participant),
        );
        overlap(
            "participants",
            tr.intersection(&te).map(|p| p.to_string()).collect(),
        );
    }
    if scheme == Scheme::HeldOutCondition {
        let (tr, te) = (
            side(members, Role::Train, |u| &u.condition),
            side(members, Role::Test, |u| &u.condition),
        );
        overlap(
            "conditions",
            tr.intersection(&te).map(|c| c.to_string()).collect(),
        );
    }
    let expected: Vec<&UserId> = match scheme {
        Scheme::WithinCondition => {
            let conditions: BTreeSet<_> = members.iter().map(|a| &a.user.condition).collect();
            if conditions.len() > 1 {
                problems.push(format!("{label}: mixes users of several conditions"));
            }
            users
                .iter()
                .filter(|u| conditions.contains(&u.condition))
                .collect()
        }
        _ => users.iter().collect(),
    };
    let missing: Vec<String> = expected
        .iter()
        .filter(|u| !seen.contains(*u))
        .map(|u| u.to_string())
        .collect();
    if !missing.is_empty() {
        problems.push(format!(
            "{label}: users in neither train nor test: {}",
            missing.join(", ")
        ));
    }
    problems
}

/// A fold's key: scheme, seed, fold number.
type FoldKey = (Scheme, Option<u32>, u32);
type Folds<'a> = BTreeMap<FoldKey, Vec<&'a Assignment>>;

fn scheme_problems(scheme: Scheme, folds: &Folds, users: &[UserId]) -> Vec<String> {
    let mut problems = Vec::new();
    let of_scheme: Vec<(&FoldKey, &Vec<&Assignment>)> =
        folds.iter().filter(|((s, _, _), _)| *s == scheme).collect();
    let expected_folds = match scheme {
        Scheme::LeaveOneUserOut | Scheme::WithinCondition => users.len(),
        Scheme::HeldOutParticipant => participants(users).len(),
        Scheme::HeldOutCondition => conditions(users).len(),
        Scheme::Benchmark => SEEDS.len(),
    };
    if of_scheme.len() != expected_folds {
        problems.push(format!(
            "{}: {} folds, expected {expected_folds}",
            scheme.name(),
            of_scheme.len()
        ));
    }
    let seeds: BTreeSet<Option<u32>> = of_scheme.iter().map(|((_, s, _), _)| *s).collect();
    let expected_seeds: BTreeSet<Option<u32>> = match scheme {
        Scheme::Benchmark => SEEDS.iter().copied().map(Some).collect(),
        _ => BTreeSet::from([None]),
    };
    if !of_scheme.is_empty() && seeds != expected_seeds {
        problems.push(format!(
            "{}: seeds {seeds:?}, expected {expected_seeds:?}",
            scheme.name()
        ));
    }
    if scheme == Scheme::Benchmark {
        problems.extend(uneven_holdouts(&of_scheme, users));
    }
    if scheme.tests_each_user_once() {
        let mut tested: BTreeMap<&UserId, usize> = BTreeMap::new();
        for (_, members) in &of_scheme {
            for a in members.iter().filter(|a| a.role == Role::Test) {
                *tested.entry(&a.user).or_default() += 1;
            }
        }
        for u in users {
            let n = tested.get(u).copied().unwrap_or(0);
            if n != 1 {
                problems.push(format!(
                    "{}: user {u} is tested {n} times, expected once",
                    scheme.name()
                ));
            }
        }
    }
    problems
}

/// The benchmark's seeds hold participants out as evenly as the study allows: how often
/// each participant is held out differs by at most one across participants (so none is
/// held out twice while another never is).
fn uneven_holdouts(
    of_scheme: &[(&FoldKey, &Vec<&Assignment>)],
    users: &[UserId],
) -> Option<String> {
    let mut held: BTreeMap<&ParticipantId, usize> =
        users.iter().map(|u| (&u.participant, 0)).collect();
    for (_, members) in of_scheme {
        for p in side(members, Role::Test, |u| &u.participant) {
            *held.entry(p).or_default() += 1;
        }
    }
    let (least, most) = (held.values().min()?, held.values().max()?);
    if most - least <= 1 {
        return None;
    }
    let named = |n: usize| {
        let ps: Vec<String> = held
            .iter()
            .filter(|(_, k)| **k == n)
            .map(|(p, _)| p.to_string())
            .collect();
        ps.join(", ")
    };
    Some(format!(
        "benchmark: {} held out in {most} seeds while {} in {least}; the seeds must hold \
         participants out as evenly as possible",
        named(*most),
        named(*least)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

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
