//! A one-class ν-SVM solver following libsvm (Chang & Lin; the solver behind
//! scikit-learn's `OneClassSVM`): SMO with second-order working-set selection (Fan, Chen
//! & Lin 2005), shrinking, and an LRU cache of kernel columns bounded in bytes, so memory
//! is O(n) rather than the n×n kernel matrix.
//!
//! Problem: min ½ αᵀQα subject to 0 ≤ αᵢ ≤ 1, Σαᵢ = νn, with Qᵢⱼ = exp(−γ‖xᵢ−xⱼ‖²).
//! Decision: f(x) = Σ αᵢ k(xᵢ, x) − ρ. As in libsvm: the first ⌊νn⌋ alphas start at 1 and
//! the next at the remainder (νn summed as scikit-learn sums it); kernel values are cached as f32; shrinking reorders the
//! variables as libsvm's swaps do; the loop stops when the maximal violating pair's gap is
//! below `tol`; ρ is the mean gradient over free alphas.

use crate::cache::ColumnCache;
pub use crate::kernel::{rbf, Point};
use crate::violation::{last_largest, AT_UPPER, OPEN};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SvmParams {
    pub gamma: f64,
    pub nu: f64,
    /// Stopping tolerance on the KKT gap (libsvm's `eps`).
    pub tol: f64,
    /// Kernel column cache bound, MiB (scikit-learn's `cache_size` defaults to 200).
    pub cache_mb: f64,
    pub shrinking: bool,
}

impl Default for SvmParams {
    fn default() -> Self {
        SvmParams {
            gamma: 0.0003,
            nu: 0.01,
            tol: 1e-3,
            cache_mb: 200.0,
            shrinking: true,
        }
    }
}

/// A fitted one-class SVM. The default has no support vectors: what a reader of a published
/// model fills in (the fit's diagnostics are not published and stay zero).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OneClassSvm {
    pub gamma: f64,
    pub nu: f64,
    pub rho: f64,
    pub support: Vec<Point>,
    /// αᵢ of each support vector (scikit-learn's `dual_coef_`).
    pub coef: Vec<f64>,
    /// Indices of the support vectors in the training data.
    pub support_index: Vec<usize>,
    pub n_train: usize,
    pub iterations: usize,
    /// Largest number of bytes the kernel cache held.
    pub cache_peak_bytes: usize,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SvmError {
    #[error("no training points")]
    Empty,
    #[error("nu {0} must be in (0, 1]")]
    BadNu(f64),
    #[error("gamma {0} must be a positive number")]
    BadGamma(f64),
    #[error("tolerance {0} must be a positive number")]
    BadTol(f64),
    #[error("training point {0} is not finite")]
    NotFinite(usize),
}

const TAU: f64 = 1e-12;

#[derive(Clone, Copy, PartialEq, Eq)]
enum Bound {
    Lower,
    Upper,
    Free,
}

/// libsvm's second-order working-set selection (WSS 3), given its first variable `i`
/// (the last of the largest −∇f below the upper bound, `None` if every one is at it).
/// `not_lower` are the candidates not at their lower bound, in their order: the only ones
/// j can be; ties go to the last, as in libsvm, so the same pair is chosen.
fn select_pair(
    i: Option<usize>,
    not_lower: impl Iterator<Item = usize>,
    grad: &[f64],
    cache: &mut ColumnCache,
    tol: f64,
) -> Option<(usize, usize)> {
    let i = i?;
    let gmax = -grad[i];
    let qi = cache.get(i);
    let qi = cache.column(qi);
    let mut gmax2 = f64::NEG_INFINITY;
    let mut j = usize::MAX;
    let mut best = f64::INFINITY;
    for t in not_lower {
        let grad_diff = gmax + grad[t];
        if grad[t] >= gmax2 {
            gmax2 = grad[t];
        }
        if grad_diff > 0.0 {
            let quad = 2.0 - 2.0 * f64::from(qi[t]);
            let obj = -(grad_diff * grad_diff) / if quad > 0.0 { quad } else { TAU };
            if obj <= best {
                best = obj;
                j = t;
            }
        }
    }
    (gmax + gmax2 >= tol && j != usize::MAX).then_some((i, j))
}

struct Solver {
    alpha: Vec<f64>,
    grad: Vec<f64>,
    /// Gradient contribution of the alphas at their upper bound (for unshrinking).
    grad_bar: Vec<f64>,
    bound: Vec<Bound>,
    /// `violation::OPEN` for a variable below its upper bound, `AT_UPPER` at it.
    open: Vec<f64>,
    /// The variables not at their lower bound, in index order.
    not_lower: Vec<usize>,
    /// The variables by position, libsvm's `active_set`: the first `active_size` are the
    /// active ones. Shrinking swaps a shrunk variable behind them and unshrinking keeps
    /// the order, which then decides ties in the working-set selection and the order of
    /// sums, so it is kept exactly as libsvm keeps it.
    order: Vec<usize>,
    active_size: usize,
    /// Whether `order` has changed from 0..l (a range needs no index loads).
    permuted: bool,
    unshrink: bool,
    tol: f64,
    cache: ColumnCache,
}

pub fn fit(x: &[Point], p: &SvmParams) -> Result<OneClassSvm, SvmError> {
    let l = x.len();
    if l == 0 {
        return Err(SvmError::Empty);
    }
    if !(p.nu > 0.0 && p.nu <= 1.0) {
        return Err(SvmError::BadNu(p.nu));
    }
    if !(p.gamma.is_finite() && p.gamma > 0.0) {
        return Err(SvmError::BadGamma(p.gamma));
    }
    if !(p.tol.is_finite() && p.tol > 0.0) {
        return Err(SvmError::BadTol(p.tol));
    }
    if let Some(i) = x.iter().position(|v| v.iter().any(|c| !c.is_finite())) {
        return Err(SvmError::NotFinite(i));
    }
    let alpha = starting_alphas(l, p.nu);
    let bound: Vec<Bound> = alpha.iter().map(|&a| bound_of(a)).collect();
    let mut s = Solver {
        not_lower: (0..l).filter(|&t| bound[t] != Bound::Lower).collect(),
        open: bound.iter().map(|&b| open_of(b)).collect(),
        bound,
        alpha,
        grad: vec![0.0; l],
        grad_bar: vec![0.0; l],
        order: (0..l).collect(),
        active_size: l,
        permuted: false,
        unshrink: false,
        tol: p.tol,
        cache: ColumnCache::new(x, p.gamma, p.cache_mb),
    };
    s.init_gradient();
    let iterations = s.optimize(p.shrinking);
    let rho = s.rho();
    let support_index: Vec<usize> = (0..l).filter(|&i| s.alpha[i] > 0.0).collect();
    Ok(OneClassSvm {
        gamma: p.gamma,
        nu: p.nu,
        rho,
        support: support_index.iter().map(|&i| x[i]).collect(),
        coef: support_index.iter().map(|&i| s.alpha[i]).collect(),
        support_index,
        n_train: l,
        iterations,
        cache_peak_bytes: s.cache.peak_bytes,
    })
}

/// libsvm's feasible start, as scikit-learn's `solve_one_class` builds it: νl summed one
/// weight at a time (not the product ν·l, which differs in the last bits: 0.01 summed 15,437
/// times is 154.37000000000458), then alphas of 1 taken from it in order while any is left.
/// The start decides the path SMO takes, so this is what makes the same support vectors.
fn starting_alphas(l: usize, nu: f64) -> Vec<f64> {
    let mut left = (0..l).fold(0.0, |sum, _| sum + nu);
    let mut alpha = vec![0.0; l];
    for a in &mut alpha {
        if left <= 0.0 {
            break;
        }
        *a = left.min(1.0);
        left -= *a;
    }
    alpha
}

fn open_of(bound: Bound) -> f64 {
    if bound == Bound::Upper {
        AT_UPPER
    } else {
        OPEN
    }
}

fn bound_of(a: f64) -> Bound {
    if a >= 1.0 {
        Bound::Upper
    } else if a <= 0.0 {
        Bound::Lower
    } else {
        Bound::Free
    }
}

impl Solver {
    /// The gradient of the starting alphas: their columns computed a batch at a time on all
    /// threads, summed in index order (the same sums as one column at a time).
    fn init_gradient(&mut self) {
        let nonzero: Vec<usize> = (0..self.alpha.len())
            .filter(|&i| self.bound[i] != Bound::Lower)
            .collect();
        for batch in nonzero.chunks(64.min(self.cache.slots())) {
            self.cache.prefetch(batch);
            for &i in batch {
                let q = self.cache.get(i);
                let q = self.cache.column(q);
                let a = self.alpha[i];
                for (g, &qj) in self.grad.iter_mut().zip(q) {
                    *g += a * f64::from(qj);
                }
                if self.bound[i] == Bound::Upper {
                    for (g, &qj) in self.grad_bar.iter_mut().zip(q) {
                        *g += f64::from(qj);
                    }
                }
            }
        }
    }

    fn optimize(&mut self, shrinking: bool) -> usize {
        let l = self.alpha.len();
        let max_iter = 10_000_000usize.max(100 * l);
        let mut counter = l.min(1000) + 1;
        let mut iter = 0;
        while iter < max_iter {
            counter -= 1;
            if counter == 0 {
                counter = l.min(1000);
                if shrinking {
                    self.shrink();
                }
            }
            let pair = match self.select_working_set() {
                Some(pair) => pair,
                None => {
                    // Optimal on the active set: check the whole problem.
                    self.reconstruct_gradient();
                    self.active_size = l;
                    match self.select_working_set() {
                        Some(pair) => {
                            counter = 1;
                            pair
                        }
                        None => break,
                    }
                }
            };
            iter += 1;
            self.step(pair);
        }
        if self.active_size < l {
            self.reconstruct_gradient();
            self.active_size = l;
        }
        iter
    }

    /// Maximal violating pair with second-order selection of j. `None` at optimality.
    fn select_working_set(&mut self) -> Option<(usize, usize)> {
        let Solver {
            order,
            active_size,
            permuted,
            grad,
            bound,
            open,
            not_lower,
            cache,
            tol,
            ..
        } = self;
        if *permuted {
            let active = &order[..*active_size];
            let i = active
                .iter()
                .copied()
                .filter(|&t| bound[t] != Bound::Upper)
                .fold(None, |i: Option<usize>, t| match i {
                    Some(i) if -grad[t] < -grad[i] => Some(i),
                    _ => Some(t),
                });
            let not_lower = active.iter().copied().filter(|&t| bound[t] != Bound::Lower);
            select_pair(i, not_lower, grad, cache, *tol)
        } else {
            // Positions are indices: the ones not at 0 are listed, ~νn of n.
            let active = *active_size;
            let i = last_largest(&grad[..active], &open[..active]);
            let not_lower = not_lower.iter().copied().take_while(|&t| t < active);
            select_pair(i, not_lower, grad, cache, *tol)
        }
    }

    fn step(&mut self, (i, j): (usize, usize)) {
        let (si, sj) = (self.cache.get(i), self.cache.get(j));
        let (qi, qj) = (self.cache.column(si), self.cache.column(sj));
        let (old_i, old_j) = (self.alpha[i], self.alpha[j]);
        let mut quad = 2.0 - 2.0 * f64::from(qi[j]);
        if quad <= 0.0 {
            quad = TAU;
        }
        let delta = (self.grad[i] - self.grad[j]) / quad;
        let sum = old_i + old_j;
        let (mut ai, mut aj) = (old_i - delta, old_j + delta);
        if sum > 1.0 {
            if ai > 1.0 {
                ai = 1.0;
                aj = sum - 1.0;
            }
        } else if aj < 0.0 {
            aj = 0.0;
            ai = sum;
        }
        if sum > 1.0 {
            if aj > 1.0 {
                aj = 1.0;
                ai = sum - 1.0;
            }
        } else if ai < 0.0 {
            ai = 0.0;
            aj = sum;
        }
        self.alpha[i] = ai;
        self.alpha[j] = aj;
        let (di, dj) = (ai - old_i, aj - old_j);
        let update = |g: &mut f64, a: f32, b: f32| *g += f64::from(a) * di + f64::from(b) * dj;
        if self.active_size == self.grad.len() {
            // Nothing shrunk: one contiguous pass the compiler vectorises.
            for ((g, &a), &b) in self.grad.iter_mut().zip(qi.iter()).zip(qj.iter()) {
                update(g, a, b);
            }
        } else {
            for &k in &self.order[..self.active_size] {
                update(&mut self.grad[k], qi[k], qj[k]);
            }
        }
        for (t, q) in [(i, qi), (j, qj)] {
            let was_upper = self.bound[t] == Bound::Upper;
            let was_lower = self.bound[t] == Bound::Lower;
            self.bound[t] = bound_of(self.alpha[t]);
            self.open[t] = open_of(self.bound[t]);
            let is_lower = self.bound[t] == Bound::Lower;
            if was_lower != is_lower {
                match self.not_lower.binary_search(&t) {
                    Ok(k) => drop(self.not_lower.remove(k)),
                    Err(k) => self.not_lower.insert(k, t),
                }
            }
            let is_upper = self.bound[t] == Bound::Upper;
            if was_upper != is_upper {
                let sign = if is_upper { 1.0 } else { -1.0 };
                for (g, &qk) in self.grad_bar.iter_mut().zip(q.iter()) {
                    *g += sign * f64::from(qk);
                }
            }
        }
    }

    fn be_shrunk(&self, t: usize, gmax1: f64, gmax2: f64) -> bool {
        match self.bound[t] {
            Bound::Upper => -self.grad[t] > gmax1,
            Bound::Lower => self.grad[t] > gmax2,
            Bound::Free => false,
        }
    }

    fn shrink(&mut self) {
        let (mut gmax1, mut gmax2) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for &t in &self.order[..self.active_size] {
            if self.bound[t] != Bound::Upper {
                gmax1 = gmax1.max(-self.grad[t]);
            }
            if self.bound[t] != Bound::Lower {
                gmax2 = gmax2.max(self.grad[t]);
            }
        }
        if !self.unshrink && gmax1 + gmax2 <= self.tol * 10.0 {
            self.unshrink = true;
            self.reconstruct_gradient();
            self.active_size = self.alpha.len();
        }
        // libsvm's loop: a shrunk variable changes places with the last active one that
        // stays.
        let mut i = 0;
        while i < self.active_size {
            if self.be_shrunk(self.order[i], gmax1, gmax2) {
                self.active_size -= 1;
                while self.active_size > i {
                    if !self.be_shrunk(self.order[self.active_size], gmax1, gmax2) {
                        self.order.swap(i, self.active_size);
                        self.permuted = true;
                        break;
                    }
                    self.active_size -= 1;
                }
            }
            i += 1;
        }
    }

    /// Gradient of the shrunk-away alphas from `grad_bar` and the free ones, summed in
    /// position order as libsvm sums them.
    fn reconstruct_gradient(&mut self) {
        let l = self.alpha.len();
        if self.active_size == l {
            return;
        }
        let (active, inactive) = self.order.split_at(self.active_size);
        for &t in inactive {
            self.grad[t] = self.grad_bar[t];
        }
        for &i in active {
            if self.bound[i] == Bound::Free {
                let q = self.cache.get(i);
                let q = self.cache.column(q);
                let a = self.alpha[i];
                for &t in inactive {
                    self.grad[t] += a * f64::from(q[t]);
                }
            }
        }
    }

    fn rho(&self) -> f64 {
        let (mut ub, mut lb) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut sum_free, mut n_free) = (0.0, 0usize);
        for &t in &self.order {
            let g = self.grad[t];
            match self.bound[t] {
                Bound::Upper => lb = lb.max(g),
                Bound::Lower => ub = ub.min(g),
                Bound::Free => {
                    n_free += 1;
                    sum_free += g;
                }
            }
        }
        if n_free > 0 {
            sum_free / n_free as f64
        } else {
            (ub + lb) / 2.0
        }
    }
}

impl OneClassSvm {
    /// f(x) = Σ αᵢ k(svᵢ, x) − ρ; inside the fROM iff f > 0.
    pub fn decision(&self, x: &Point) -> f64 {
        self.support
            .iter()
            .zip(&self.coef)
            .map(|(s, a)| a * rbf(self.gamma, s, x))
            .sum::<f64>()
            - self.rho
    }
}
