//! The GRACE model (Liu et al., HRI 2025) as `baseline --method grace`: a functional-score
//! autoencoder whose latent z_u places users with the same condition together, and a
//! classifier F([z_u; θ]) of whether θ lies in the user's fROM, trained per fold on the
//! fold's training users only. docs/researchers.md ("The GRACE model") gives every choice
//! the paper leaves open; the constants below are those choices.
//!
//! Deterministic: every sum in a fixed order (the classifier's batches in fixed-size
//! shares, [`classifier`]), seeded from the model seed and the fold; folds run side by
//! side, each writing only its own predictions, so the bytes do not depend on the thread
//! count.

mod classifier;
mod lanes;
mod net;
mod order;

use classifier::{Examples, Labels};
use evaluator::score::Scoring;
use net::{Adam, Mlp};
use rayon::prelude::*;
use release_reader::read::Release;
use release_reader::scan::column;
use release_views::ResearchError;
use release_views::{release_schema::ReleaseSchema, sigma::Sigma};
use schema::rng::Rng;
use schema::tables::IN_UNION;
use schema::Table;

/// Hidden width of every layer, latent size k, and the contrastive margin m.
pub const HIDDEN: usize = 16;
pub const LATENT: usize = 4;
pub const MARGIN: f32 = 1.0;
/// Weight of the contrastive term against the reconstruction error.
pub const CONTRASTIVE_WEIGHT: f32 = 1.0;
/// The autoencoder: full-batch Adam steps over the fold's training users, and their rate.
pub const AUTOENCODER_STEPS: usize = 500;
pub const AUTOENCODER_RATE: f32 = 1e-3;
/// The classifier: the paper's Adam rate and batch.
pub const RATE: f32 = 5e-4;
pub const BATCH: usize = 4096;
/// Angles enter the classifier in units of 180°.
const DEGREES: f32 = 180.0;

#[derive(Debug, Clone, Copy)]
pub struct GraceOptions {
    pub epochs: usize,
    pub seed: u64,
    pub points: Points,
}

/// What one epoch of the classifier passes over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Points {
    /// The paper's schedule: every Θ_union point of every training user once, shuffled.
    All,
    /// This many Θ_union points per training user, drawn uniformly with replacement.
    PerUser(usize),
}

impl std::str::FromStr for Points {
    type Err = String;

    fn from_str(s: &str) -> Result<Points, String> {
        match s {
            "all" => Ok(Points::All),
            _ => match s.parse::<usize>() {
                Ok(0) => Err("grace needs at least one point per user and epoch".into()),
                Ok(n) => Ok(Points::PerUser(n)),
                Err(_) => Err(format!("{s:?} is neither `all` nor a count of points")),
            },
        }
    }
}

impl std::fmt::Display for Points {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Points::All => f.write_str("all"),
            Points::PerUser(n) => write!(f, "{n}"),
        }
    }
}

/// What every fold's model is trained from: each user's σ and each Θ_union point's θ.
pub struct Inputs {
    sigma: Sigma,
    /// Per Θ_union point (in Θ_union order), its four angles over [`DEGREES`].
    theta: Vec<[f32; 4]>,
}

impl Inputs {
    pub fn read(release: &Release, scoring: &Scoring) -> Result<Inputs, ResearchError> {
        let sigma = Sigma::read(release)?;
        let dofs = ReleaseSchema::read(release)?.dofs;
        let path = release.checked_path(Table::Grid)?;
        let mut columns: Vec<&str> = dofs.iter().map(String::as_str).collect();
        columns.push(IN_UNION);
        // Read at random by every training step.
        let mut theta = schema::memory::huge_page_vec(scoring.union.len());
        for batch in release_reader::scan::batches(&path, &columns)? {
            let batch = batch?;
            let inside = column::<arrow_array::BooleanArray>(&path, &batch, IN_UNION)?;
            let angles = dofs
                .iter()
                .map(|d| column::<arrow_array::Float64Array>(&path, &batch, d))
                .collect::<Result<Vec<_>, _>>()?;
            for i in 0..batch.num_rows() {
                if inside.value(i) {
                    theta.push(std::array::from_fn(|d| angles[d].value(i) as f32 / DEGREES));
                }
            }
        }
        if theta.len() != scoring.union.len() {
            return Err(ResearchError::refused(
                &path,
                format!(
                    "{} points are in Θ_union, the labels have {}",
                    theta.len(),
                    scoring.union.len()
                ),
            ));
        }
        Ok(Inputs { sigma, theta })
    }
}

/// Per fold k and test user j, the model's probability at every Θ_union point.
pub fn predict(scoring: &Scoring, inputs: &Inputs, options: GraceOptions) -> Vec<Vec<Vec<f32>>> {
    (0..scoring.folds.len())
        .into_par_iter()
        .map(|k| predict_fold(scoring, inputs, options, k))
        .collect()
}

fn predict_fold(
    scoring: &Scoring,
    inputs: &Inputs,
    options: GraceOptions,
    k: usize,
) -> Vec<Vec<f32>> {
    let fold = &scoring.folds[k];
    let mut rng =
        Rng::new(options.seed).fork(u64::from(fold.seed.unwrap_or(0)) << 32 | u64::from(fold.fold));
    let train_sigma = |u: &str| inputs.sigma.by_user.get(u).cloned().unwrap_or_default();
    let items = inputs.sigma.items.len();
    // A missing σ value is the training users' mean of that item.
    let rows: Vec<Vec<Option<f64>>> = fold
        .train
        .iter()
        .map(|u| train_sigma(&u.to_string()))
        .collect();
    let means: Vec<f32> = (0..items)
        .map(|i| {
            let known: Vec<f64> = rows
                .iter()
                .filter_map(|r| r.get(i).copied().flatten())
                .collect();
            if known.is_empty() {
                0.0
            } else {
                (known.iter().sum::<f64>() / known.len() as f64) as f32
            }
        })
        .collect();
    let complete = |row: &[Option<f64>]| -> Vec<f32> {
        (0..items)
            .map(|i| row.get(i).copied().flatten().map_or(means[i], |v| v as f32))
            .collect()
    };
    let sigma: Vec<Vec<f32>> = rows.iter().map(|r| complete(r)).collect();
    let conditions: Vec<&str> = fold.train.iter().map(|u| u.condition.0.as_str()).collect();
    let encoder = train_autoencoder(&sigma, &conditions, &mut rng);
    let latent = |s: &[f32]| -> [f32; LATENT] {
        let z = encoder.output(s);
        std::array::from_fn(|d| z[d])
    };
    let z_train: Vec<[f32; LATENT]> = sigma.iter().map(|s| latent(s)).collect();
    let labels: Vec<&release_views::labels::Bits> = scoring.train[k]
        .iter()
        .map(|&b| &scoring.book.truth[b])
        .collect();
    let labels = Labels::of(&labels);
    let examples = Examples {
        z: &z_train,
        labels: &labels,
        theta: &inputs.theta,
    };
    let net = train_classifier(&examples, options, &mut rng);
    fold.test
        .iter()
        .map(|u| {
            let z = latent(&complete(&train_sigma(&u.to_string())));
            classifier::probabilities(&net, &z, &inputs.theta)
        })
        .collect()
}

/// Encoder σ → 16 → z (k = 4), decoder z → 16 → σ̂, trained together on MSE plus the
/// contrastive term over every pair of training users; the encoder is returned.
fn train_autoencoder(sigma: &[Vec<f32>], conditions: &[&str], rng: &mut Rng) -> Mlp {
    let items = sigma.first().map_or(0, Vec::len);
    let mut encoder = Mlp::new(&[items, HIDDEN, LATENT], rng);
    let mut decoder = Mlp::new(&[LATENT, HIDDEN, items], rng);
    let (mut adam_e, mut adam_d) = (
        Adam::new(&encoder, AUTOENCODER_RATE),
        Adam::new(&decoder, AUTOENCODER_RATE),
    );
    let n = sigma.len();
    let pairs = (n * n.saturating_sub(1) / 2).max(1) as f32;
    for _ in 0..AUTOENCODER_STEPS {
        let (mut ge, mut gd) = (encoder.zeroed(), decoder.zeroed());
        let traces: Vec<_> = sigma.iter().map(|s| encoder.forward(s)).collect();
        let z: Vec<&Vec<f32>> = traces
            .iter()
            .map(|t| t.values.last().expect("an output"))
            .collect();
        let mut dz: Vec<Vec<f32>> = vec![vec![0.0; LATENT]; n];
        for u in 0..n {
            let trace = decoder.forward(z[u]);
            let out = trace.values.last().expect("an output");
            let d: Vec<f32> = out
                .iter()
                .zip(&sigma[u])
                .map(|(x, s)| 2.0 * (x - s) / (items as f32 * n as f32))
                .collect();
            let back = decoder.backward(&trace, &d, &mut gd);
            dz[u].iter_mut().zip(back).for_each(|(a, b)| *a += b);
        }
        for i in 0..n {
            for j in i + 1..n {
                let diff: Vec<f32> = z[i].iter().zip(z[j]).map(|(a, b)| a - b).collect();
                let distance = diff.iter().map(|d| d * d).sum::<f32>().sqrt();
                // Same condition: pull together (d²); different: push apart to m ((m − d)₊²).
                let factor = if conditions[i] == conditions[j] {
                    2.0
                } else if distance < MARGIN && distance > 0.0 {
                    -2.0 * (MARGIN - distance) / distance
                } else {
                    0.0
                };
                let scale = CONTRASTIVE_WEIGHT * factor / pairs;
                for d in 0..LATENT {
                    dz[i][d] += scale * diff[d];
                    dz[j][d] -= scale * diff[d];
                }
            }
        }
        for u in 0..n {
            encoder.backward(&traces[u], &dz[u], &mut ge);
        }
        adam_d.step(&mut decoder, &gd, 1);
        adam_e.step(&mut encoder, &ge, 1);
    }
    encoder
}

/// F([z; θ]): three fully connected layers (16, 16, 1) on binary cross-entropy, Adam at
/// the paper's rate and batch, for `options.epochs` passes over `options.points`.
fn train_classifier(examples: &Examples, options: GraceOptions, rng: &mut Rng) -> Mlp {
    let mut net = Mlp::new(&[classifier::INPUTS, HIDDEN, HIDDEN, 1], rng);
    let mut adam = Adam::new(&net, RATE);
    let (users, points) = (examples.z.len(), examples.theta.len());
    let (mut draws, mut order) = (Vec::new(), Vec::new());
    for _ in 0..options.epochs {
        match options.points {
            Points::All => {
                order::shuffle_into(users * points, |r| every_point(r, points), rng, &mut order)
            }
            Points::PerUser(n) => {
                draws.clear();
                draws.extend(
                    (0..users as u32)
                        .flat_map(|u| std::iter::repeat_n(u, n))
                        .map(|u| (u, rng.below(points) as u32)),
                );
                let drawn = |r: std::ops::Range<usize>| draws[r].iter().copied();
                order::shuffle_into(draws.len(), drawn, rng, &mut order);
            }
        }
        for batch in order.chunks(BATCH) {
            let grads = classifier::batch_gradient(&net, examples, batch);
            adam.step(&mut net, &grads, batch.len());
        }
    }
    net
}

/// The (user, point) pairs at `range` of the order user by user, point by point.
fn every_point(range: std::ops::Range<usize>, points: usize) -> impl Iterator<Item = (u32, u32)> {
    let (mut user, mut point) = (range.start / points, range.start % points);
    range.map(move |_| {
        let pair = (user as u32, point as u32);
        point += 1;
        if point == points {
            (user, point) = (user + 1, 0);
        }
        pair
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_are_all_or_a_positive_count_and_print_as_given() {
        assert_eq!("all".parse::<Points>(), Ok(Points::All));
        assert_eq!("98304".parse::<Points>(), Ok(Points::PerUser(98_304)));
        assert!("0"
            .parse::<Points>()
            .unwrap_err()
            .contains("at least one point"));
        assert!("ten"
            .parse::<Points>()
            .unwrap_err()
            .contains("neither `all`"));
        assert_eq!(Points::All.to_string(), "all");
        assert_eq!(Points::PerUser(5).to_string(), "5");
    }

    #[test]
    fn every_point_counts_user_by_user_from_any_start() {
        let pairs: Vec<(u32, u32)> = every_point(4..9, 3).collect();
        assert_eq!(pairs, [(1, 1), (1, 2), (2, 0), (2, 1), (2, 2)]);
    }
}
