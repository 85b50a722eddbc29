//! Train/test splits as a release records them (docs/design.md §8) and the proof that none leaks:
//! a release lists each fold's test users, the fold trains on the rest of its pool; for
//! participant-level schemes no participant, for the condition-level scheme no condition,
//! on both sides of a fold, and every user tested exactly once where the scheme promises it.
//! The proof runs when a release is built and again in `verify`.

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

/// As splits.parquet and `--scheme` name it.
impl serde::Serialize for Scheme {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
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

    /// The users a fold draws its train users from.
    pub fn pool(self) -> Pool {
        match self {
            Scheme::WithinCondition => Pool::SameCondition,
            _ => Pool::Everyone,
        }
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

/// One row of `splits.parquet`: a user tested in one fold of one scheme. The fold trains
/// on the rest of its pool ([`Scheme::pool`]), so the table grows with users, not with
/// users × folds.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Assignment {
    pub scheme: Scheme,
    /// The seed, for schemes that draw at random.
    pub seed: Option<u32>,
    pub fold: u32,
    pub user: UserId,
}

/// The users a fold of `scheme` draws from, given the users it tests: every user of the
/// release, or for `within-condition` the users of the tested users' condition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pool {
    Everyone,
    SameCondition,
}

/// A fold's train users: the users of its pool it does not test, in `users` order.
pub fn train_users<'a>(scheme: Scheme, test: &[UserId], users: &'a [UserId]) -> Vec<&'a UserId> {
    let tested: BTreeSet<&UserId> = test.iter().collect();
    let conditions: BTreeSet<&ConditionId> = test.iter().map(|u| &u.condition).collect();
    users
        .iter()
        .filter(|u| !tested.contains(u))
        .filter(|u| scheme.pool() == Pool::Everyone || conditions.contains(&u.condition))
        .collect()
}

/// The users' participants, sorted and once each.
pub fn participants(users: &[UserId]) -> Vec<ParticipantId> {
    let set: BTreeSet<_> = users.iter().map(|u| u.participant.clone()).collect();
    set.into_iter().collect()
}

/// The users' conditions, sorted and once each.
pub fn conditions(users: &[UserId]) -> Vec<ConditionId> {
    let set: BTreeSet<_> = users.iter().map(|u| u.condition.clone()).collect();
    set.into_iter().collect()
}

/// How many users of the release each participant and each condition has.
struct Census<'a> {
    users: BTreeSet<&'a UserId>,
    per_participant: BTreeMap<&'a ParticipantId, usize>,
    per_condition: BTreeMap<&'a ConditionId, usize>,
}

impl<'a> Census<'a> {
    fn new(users: &'a [UserId]) -> Census<'a> {
        let mut census = Census {
            users: BTreeSet::new(),
            per_participant: BTreeMap::new(),
            per_condition: BTreeMap::new(),
        };
        for u in users {
            census.users.insert(u);
            *census.per_participant.entry(&u.participant).or_default() += 1;
            *census.per_condition.entry(&u.condition).or_default() += 1;
        }
        census
    }
}

/// What is wrong with `splits` as splits of `users`; empty when there is no leakage and
/// every scheme is complete. Its cost grows as rows × log(rows): each fold is checked
/// against counts of the release's users, never against the users one by one.
pub fn leakage_problems(users: &[UserId], splits: &[Assignment]) -> Vec<String> {
    let census = Census::new(users);
    let mut problems = Vec::new();
    let mut folds: Folds = BTreeMap::new();
    for a in splits {
        if !census.users.contains(&a.user) {
            problems.push(format!(
                "{} fold {}: user {} is not a user of the release",
                a.scheme.name(),
                a.fold,
                a.user
            ));
        }
        folds.entry((a.scheme, a.seed, a.fold)).or_default().push(a);
    }
    for ((scheme, seed, fold), tested) in &folds {
        let label = fold_label(*scheme, *seed, *fold);
        problems.extend(fold_problems(&label, *scheme, tested, &census));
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

/// How many of a fold's test users each key (participant, condition) has.
fn tally<'a, T: Ord>(
    tested: &[&'a Assignment],
    key: impl Fn(&'a UserId) -> T,
) -> BTreeMap<T, usize> {
    let mut out = BTreeMap::new();
    for a in tested {
        *out.entry(key(&a.user)).or_default() += 1;
    }
    out
}

/// The keys of `tested` (participants or conditions) that also have users in the fold's
/// training side: fewer test users than the release has.
fn straddling<T: Ord + ToString>(
    tested: BTreeMap<&T, usize>,
    release: &BTreeMap<&T, usize>,
) -> Vec<String> {
    tested
        .into_iter()
        .filter(|(k, n)| release.get(k).is_some_and(|all| all > n))
        .map(|(k, _)| k.to_string())
        .collect()
}

fn fold_problems(
    label: &str,
    scheme: Scheme,
    tested: &[&Assignment],
    census: &Census,
) -> Vec<String> {
    let mut problems = Vec::new();
    let mut seen = BTreeSet::new();
    for a in tested {
        if !seen.insert(&a.user) {
            problems.push(format!("{label}: user {} is listed twice", a.user));
        }
    }
    let conditions = tally(tested, |u| &u.condition);
    let pool = match scheme.pool() {
        Pool::Everyone => census.users.len(),
        Pool::SameCondition => conditions
            .keys()
            .map(|c| census.per_condition.get(c).copied().unwrap_or(0))
            .sum(),
    };
    if pool <= seen.len() {
        problems.push(format!(
            "{label}: tests every user of its pool and trains on none"
        ));
    }
    let mut overlap = |what: &str, both: Vec<String>| {
        if !both.is_empty() {
            problems.push(format!(
                "{label}: {what} in both train and test: {}",
                both.join(", ")
            ));
        }
    };
    if scheme.participant_level() {
        let participants = tally(tested, |u| &u.participant);
        overlap(
            "participants",
            straddling(participants, &census.per_participant),
        );
    }
    if scheme == Scheme::HeldOutCondition {
        overlap(
            "conditions",
            straddling(conditions.clone(), &census.per_condition),
        );
    }
    let one = match scheme {
        Scheme::LeaveOneUserOut | Scheme::WithinCondition => Some(("users", seen.len())),
        Scheme::HeldOutParticipant => {
            Some(("participants", tally(tested, |u| &u.participant).len()))
        }
        Scheme::HeldOutCondition => Some(("conditions", conditions.len())),
        Scheme::Benchmark => None,
    };
    if let Some((what, n)) = one.filter(|(_, n)| *n != 1) {
        problems.push(format!("{label}: tests {n} {what}, expected one"));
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
            for a in members.iter() {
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
        for p in tally(members, |u| &u.participant).into_keys() {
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
