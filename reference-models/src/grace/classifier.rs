//! The classifier F([z; θ]) on whole batches: [z (4); θ (4)] → 16 → 16 → 1, ReLU between
//! layers, a sigmoid and binary cross-entropy on the output.
//!
//! Examples go through in blocks of [`LANES`], one example per lane, every value of a
//! layer one vector of lanes ([`super::lanes`]): each lane does the arithmetic of one
//! example, operation by operation, in a fixed order, so which vector the CPU has never
//! changes a bit. A batch is cut into shares of [`SHARE`] examples, a fixed size: each share
//! sums its examples' gradients per lane, its lanes are added in a fixed tree, and the
//! shares in order — so the same bytes come out on one thread or many.

#[cfg(target_arch = "x86_64")]
use super::lanes::Avx;
use super::lanes::{Lanes, Portable, LANES};
use super::net::{Dense, Mlp};
use super::{HIDDEN, LATENT};
use rayon::prelude::*;
use release_views::labels::Bits;

/// Examples whose gradients one task sums; a batch of 4096 is eight shares.
pub const SHARE: usize = 512;
/// The classifier's input: the user's latent z, then θ.
pub const INPUTS: usize = LATENT + 4;

/// One vector of lanes per parameter of the classifier (`w[o][i]`: output o, input i): as
/// its weights, each weight in every lane, so that the kernels only load them; as a
/// share's gradient, each lane a partial sum.
struct Parameters<L> {
    w1: [[L; INPUTS]; HIDDEN],
    b1: [L; HIDDEN],
    w2: [[L; HIDDEN]; HIDDEN],
    b2: [L; HIDDEN],
    w3: [L; HIDDEN],
    b3: L,
}

impl<L: Lanes> Parameters<L> {
    #[inline(always)]
    fn weights(net: &Mlp) -> Box<Parameters<L>> {
        let [l1, l2, l3] = &net.layers[..] else {
            unreachable!("the classifier has three layers")
        };
        let splat = |w: &[f32], o: usize| L::splat(w[o]);
        Box::new(Parameters {
            w1: std::array::from_fn(|o| std::array::from_fn(|i| splat(&l1.w, o * INPUTS + i))),
            b1: std::array::from_fn(|o| splat(&l1.b, o)),
            w2: std::array::from_fn(|o| std::array::from_fn(|i| splat(&l2.w, o * HIDDEN + i))),
            b2: std::array::from_fn(|o| splat(&l2.b, o)),
            w3: std::array::from_fn(|i| splat(&l3.w, i)),
            b3: splat(&l3.b, 0),
        })
    }

    #[inline(always)]
    fn zero() -> Box<Parameters<L>> {
        let z = L::zero();
        Box::new(Parameters {
            w1: [[z; INPUTS]; HIDDEN],
            b1: [z; HIDDEN],
            w2: [[z; HIDDEN]; HIDDEN],
            b2: [z; HIDDEN],
            w3: [z; HIDDEN],
            b3: z,
        })
    }

    /// The parameters in layer order (w1, b1, w2, b2, w3, b3), each one's lanes summed.
    #[inline(always)]
    fn sums(&self) -> Vec<f32> {
        let flat = self
            .w1
            .iter()
            .flatten()
            .chain(&self.b1)
            .chain(self.w2.iter().flatten())
            .chain(&self.b2)
            .chain(&self.w3)
            .chain(std::iter::once(&self.b3));
        flat.map(|v| v.sum()).collect()
    }
}

/// What a batch's examples are drawn from: each training user's z and labels, each
/// Θ_union point's θ.
pub struct Examples<'a> {
    pub z: &'a [[f32; LATENT]],
    pub labels: &'a Labels,
    pub theta: &'a [[f32; 4]],
}

/// The training users' labels at every Θ_union point, one user after another in one
/// buffer on huge pages: every training step reads them at random.
pub struct Labels {
    words: Vec<u64>,
    per_user: usize,
}

impl Labels {
    pub fn of(users: &[&Bits]) -> Labels {
        let per_user = users.first().map_or(0, |b| b.words().len());
        let mut words = schema::memory::huge_page_vec(per_user * users.len());
        users
            .iter()
            .for_each(|b| words.extend_from_slice(b.words()));
        Labels { words, per_user }
    }

    #[inline(always)]
    fn get(&self, user: usize, point: usize) -> bool {
        self.words[user * self.per_user + point / 64] >> (point % 64) & 1 == 1
    }
}

/// A block's inputs, one example per lane; a lane past the examples' end has weight 0.
struct Block {
    x: [[f32; LANES]; INPUTS],
    y: [f32; LANES],
    live: [f32; LANES],
}

struct Activations<L> {
    h1: [L; HIDDEN],
    h2: [L; HIDDEN],
    logit: L,
}

/// `b + W x`, each output's sum over the inputs in order; eight outputs at a time (what
/// fits the registers beside an input and a weight).
#[inline(always)]
fn dense<L: Lanes, const I: usize, const O: usize>(
    w: &[[L; I]; O],
    b: &[L; O],
    x: &[L; I],
) -> [L; O] {
    let mut y = [L::zero(); O];
    for half in (0..O).step_by(8) {
        let mut acc: [L; 8] = std::array::from_fn(|o| b[half + o]);
        for (i, &xi) in x.iter().enumerate() {
            for (o, acc) in acc.iter_mut().enumerate() {
                *acc = acc.add_product(w[half + o][i], xi);
            }
        }
        y[half..half + 8].copy_from_slice(&acc);
    }
    y
}

#[inline(always)]
fn relu<L: Lanes, const O: usize>(y: &mut [L; O]) {
    for v in y.iter_mut() {
        *v = v.where_positive(*v);
    }
}

#[inline(always)]
fn forward<L: Lanes>(p: &Parameters<L>, x: &[L; INPUTS]) -> Activations<L> {
    let mut h1 = dense(&p.w1, &p.b1, x);
    relu(&mut h1);
    let mut h2 = dense(&p.w2, &p.b2, &h1);
    relu(&mut h2);
    let mut logit = p.b3;
    for (i, &h) in h2.iter().enumerate() {
        logit = logit.add_product(p.w3[i], h);
    }
    Activations { h1, h2, logit }
}

/// Adds `dy · xᵀ` per lane to `g`, and `dy` to `gb`.
#[inline(always)]
fn outer<L: Lanes, const I: usize, const O: usize>(
    dy: &[L; O],
    x: &[L; I],
    g: &mut [[L; I]; O],
    gb: &mut [L; O],
) {
    for o in 0..O {
        let d = dy[o];
        for i in 0..I {
            g[o][i] = g[o][i].add_product(d, x[i]);
        }
        gb[o] = gb[o].add(d);
    }
}

/// dL/dlogit is `sigmoid(logit) − y`; adds the block's gradients to `g`.
#[inline(always)]
fn backward<L: Lanes>(
    p: &Parameters<L>,
    block: &Block,
    x: &[L; INPUTS],
    a: &Activations<L>,
    g: &mut Parameters<L>,
) {
    let out = L::of(&a.logit.to_array().map(sigmoid));
    let d3 = out.sub(L::of(&block.y)).where_positive(L::of(&block.live));
    let mut d2 = [L::zero(); HIDDEN];
    for (o, d2) in d2.iter_mut().enumerate() {
        g.w3[o] = g.w3[o].add_product(d3, a.h2[o]);
        *d2 = d3.mul(p.w3[o]).where_positive(a.h2[o]);
    }
    g.b3 = g.b3.add(d3);
    outer(&d2, &a.h1, &mut g.w2, &mut g.b2);
    let mut d1 = [L::zero(); HIDDEN];
    for (o, &d) in d2.iter().enumerate() {
        for (i, d1) in d1.iter_mut().enumerate() {
            *d1 = d1.add_product(d, p.w2[o][i]);
        }
    }
    for (d1, &h1) in d1.iter_mut().zip(&a.h1) {
        *d1 = d1.where_positive(h1);
    }
    outer(&d1, x, &mut g.w1, &mut g.b1);
}

pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

impl Examples<'_> {
    /// The block of `draws` (user, point) pairs, lanes past their end not live.
    fn block(&self, draws: &[(u32, u32)]) -> Block {
        let mut block = Block {
            x: [[0.0; LANES]; INPUTS],
            y: [0.0; LANES],
            live: [0.0; LANES],
        };
        for (l, &(u, p)) in draws.iter().enumerate() {
            let (u, p) = (u as usize, p as usize);
            for d in 0..LATENT {
                block.x[d][l] = self.z[u][d];
            }
            for d in 0..4 {
                block.x[LATENT + d][l] = self.theta[p][d];
            }
            block.y[l] = if self.labels.get(u, p) { 1.0 } else { 0.0 };
            block.live[l] = 1.0;
        }
        block
    }
}

/// The sum of the batch's examples' gradients, as layers for Adam.
pub fn batch_gradient(net: &Mlp, examples: &Examples, draws: &[(u32, u32)]) -> Vec<Dense> {
    let shares: Vec<Vec<f32>> = draws
        .par_chunks(SHARE)
        .map(|share| share_gradient(net, examples, share))
        .collect();
    let mut sum = shares[0].clone();
    for share in &shares[1..] {
        sum.iter_mut().zip(share).for_each(|(s, g)| *s += g);
    }
    as_layers(net, &sum)
}

/// One share's gradient, its parameters in layer order (w1, b1, w2, b2, w3, b3).
fn share_gradient(net: &Mlp, examples: &Examples, share: &[(u32, u32)]) -> Vec<f32> {
    // The share's inputs are gathered before any is used: the reads of θ and the labels
    // at random points are independent, so their cache misses overlap.
    let blocks: Vec<Block> = share.chunks(LANES).map(|d| examples.block(d)).collect();
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX (checked just above).
        return unsafe { gradient_avx(net, &blocks) };
    }
    gradient::<Portable>(net, &blocks)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn gradient_avx(net: &Mlp, blocks: &[Block]) -> Vec<f32> {
    gradient::<Avx>(net, blocks)
}

#[inline(always)]
fn gradient<L: Lanes>(net: &Mlp, blocks: &[Block]) -> Vec<f32> {
    let p = Parameters::<L>::weights(net);
    let mut g = Parameters::<L>::zero();
    for block in blocks {
        let x = block.x.each_ref().map(L::of);
        let a = forward(&p, &x);
        backward(&p, block, &x, &a, &mut g);
    }
    g.sums()
}

fn as_layers(net: &Mlp, flat: &[f32]) -> Vec<Dense> {
    let mut rest = flat;
    let mut take = |n: usize| {
        let (head, tail) = rest.split_at(n);
        rest = tail;
        head.to_vec()
    };
    net.layers
        .iter()
        .map(|layer| {
            let w = take(layer.w.len());
            let b = take(layer.b.len());
            Dense {
                w,
                b,
                ..layer.zeroed()
            }
        })
        .collect()
}

/// F's probability at every point of `theta` for a user of latent `z`.
pub fn probabilities(net: &Mlp, z: &[f32; LATENT], theta: &[[f32; 4]]) -> Vec<f32> {
    let mut out = vec![0.0; theta.len()];
    out.par_chunks_mut(SHARE)
        .zip(theta.par_chunks(SHARE))
        .for_each(|(out, theta)| {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx") {
                // SAFETY: the CPU has AVX (checked just above).
                return unsafe { probabilities_avx(net, z, theta, out) };
            }
            probabilities_into::<Portable>(net, z, theta, out)
        });
    out
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn probabilities_avx(net: &Mlp, z: &[f32; LATENT], theta: &[[f32; 4]], out: &mut [f32]) {
    probabilities_into::<Avx>(net, z, theta, out)
}

#[inline(always)]
fn probabilities_into<L: Lanes>(net: &Mlp, z: &[f32; LATENT], theta: &[[f32; 4]], out: &mut [f32]) {
    let p = Parameters::<L>::weights(net);
    for (out, theta) in out.chunks_mut(LANES).zip(theta.chunks(LANES)) {
        let mut angles = [[0.0; LANES]; 4];
        for (l, t) in theta.iter().enumerate() {
            for d in 0..4 {
                angles[d][l] = t[d];
            }
        }
        let x: [L; INPUTS] = std::array::from_fn(|d| match d.checked_sub(LATENT) {
            None => L::splat(z[d]),
            Some(d) => L::of(&angles[d]),
        });
        let logits = forward(&p, &x).logit.to_array();
        for (o, logit) in out.iter_mut().zip(logits) {
            *o = sigmoid(logit);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use schema::rng::Rng;

    fn bit_patterns(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// The batch kernels give what the per-example layers of `net.rs` give, to rounding,
    /// and the same bits on either lane implementation.
    #[test]
    fn a_batch_is_the_sum_of_its_examples() {
        let mut rng = Rng::new(3);
        let net = Mlp::new(&[INPUTS, HIDDEN, HIDDEN, 1], &mut rng);
        let z: Vec<[f32; LATENT]> = (0..3)
            .map(|_| std::array::from_fn(|_| rng.uniform(-1.0, 1.0) as f32))
            .collect();
        let theta: Vec<[f32; 4]> = (0..50)
            .map(|_| std::array::from_fn(|_| rng.uniform(-1.0, 1.0) as f32))
            .collect();
        let bits: Vec<Bits> = (0..3)
            .map(|_| {
                let mut b = Bits::new(50);
                (0..50).filter(|_| rng.chance(0.5)).for_each(|i| b.set(i));
                b
            })
            .collect();
        let labels = Labels::of(&bits.iter().collect::<Vec<_>>());
        let examples = Examples {
            z: &z,
            labels: &labels,
            theta: &theta,
        };
        // 1,301 draws: three shares, the last one's last block part empty.
        let draws: Vec<(u32, u32)> = (0..1301)
            .map(|_| (rng.below(3) as u32, rng.below(50) as u32))
            .collect();
        let batch = batch_gradient(&net, &examples, &draws);
        let mut expected = net.zeroed();
        for &(u, p) in &draws {
            let (u, p) = (u as usize, p as usize);
            let x: Vec<f32> = z[u].iter().chain(&theta[p]).copied().collect();
            let trace = net.forward(&x);
            let y = if bits[u].get(p) { 1.0 } else { 0.0 };
            let out = sigmoid(trace.values[3][0]);
            net.backward(&trace, &[out - y], &mut expected);
        }
        for (k, (got, want)) in batch.iter().zip(&expected).enumerate() {
            for (g, w) in got.w.iter().chain(&got.b).zip(want.w.iter().chain(&want.b)) {
                assert!(
                    (g - w).abs() <= 1e-4 * w.abs().max(1.0),
                    "layer {k}: {g} vs {w}"
                );
            }
        }
        // Portable lanes and AVX lanes: the same bits.
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            let blocks: Vec<Block> = draws.chunks(LANES).map(|d| examples.block(d)).collect();
            let portable = gradient::<Portable>(&net, &blocks);
            // SAFETY: the CPU has AVX.
            let avx = unsafe { gradient_avx(&net, &blocks) };
            assert_eq!(bit_patterns(&portable), bit_patterns(&avx));
            let mut on_avx = vec![0.0; theta.len()];
            unsafe { probabilities_avx(&net, &z[0], &theta, &mut on_avx) };
            let mut on_any = vec![0.0; theta.len()];
            probabilities_into::<Portable>(&net, &z[0], &theta, &mut on_any);
            assert_eq!(bit_patterns(&on_any), bit_patterns(&on_avx));
        }
        let probabilities = probabilities(&net, &z[1], &theta);
        for (p, t) in probabilities.iter().zip(&theta) {
            let x: Vec<f32> = z[1].iter().chain(t).copied().collect();
            assert!((p - sigmoid(net.output(&x)[0])).abs() < 1e-6);
        }
    }
}
