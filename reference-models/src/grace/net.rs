//! The small dense networks of the GRACE model, by hand: fully connected layers on f32,
//! ReLU between them, and Adam, one example at a time (the autoencoder; the classifier's
//! batches go through [`super::classifier`]). A fixed order of every sum, so the same
//! seed gives the same weights on any machine and thread count.

use schema::rng::Rng;

/// A fully connected layer `y = W x + b`, `W` row-major (outputs × inputs).
#[derive(Debug, Clone)]
pub struct Dense {
    pub inputs: usize,
    pub outputs: usize,
    pub w: Vec<f32>,
    pub b: Vec<f32>,
}

impl Dense {
    /// He-uniform weights (±√(6 / inputs)), zero biases.
    pub fn new(inputs: usize, outputs: usize, rng: &mut Rng) -> Dense {
        let limit = (6.0 / inputs as f64).sqrt();
        let w = (0..inputs * outputs)
            .map(|_| rng.uniform(-limit, limit) as f32)
            .collect();
        Dense {
            inputs,
            outputs,
            w,
            b: vec![0.0; outputs],
        }
    }

    pub fn forward(&self, x: &[f32], y: &mut [f32]) {
        for (o, out) in y.iter_mut().enumerate() {
            let row = &self.w[o * self.inputs..(o + 1) * self.inputs];
            *out = self.b[o] + row.iter().zip(x).map(|(w, x)| w * x).sum::<f32>();
        }
    }

    /// Adds this example's gradients to `grad` and writes dL/dx to `dx`, given dL/dy.
    pub fn backward(&self, x: &[f32], dy: &[f32], grad: &mut Dense, dx: &mut [f32]) {
        dx.iter_mut().for_each(|v| *v = 0.0);
        for (o, &g) in dy.iter().enumerate() {
            grad.b[o] += g;
            let row = &self.w[o * self.inputs..(o + 1) * self.inputs];
            let grow = &mut grad.w[o * self.inputs..(o + 1) * self.inputs];
            for i in 0..self.inputs {
                grow[i] += g * x[i];
                dx[i] += g * row[i];
            }
        }
    }

    pub fn zeroed(&self) -> Dense {
        Dense {
            inputs: self.inputs,
            outputs: self.outputs,
            w: vec![0.0; self.w.len()],
            b: vec![0.0; self.b.len()],
        }
    }
}

/// Layers applied in turn, ReLU after every layer but the last.
#[derive(Debug, Clone)]
pub struct Mlp {
    pub layers: Vec<Dense>,
}

/// The activations of one forward pass, kept for the backward pass.
#[derive(Default)]
pub struct Trace {
    /// The input of each layer, then the output of the last.
    pub values: Vec<Vec<f32>>,
}

impl Mlp {
    pub fn new(sizes: &[usize], rng: &mut Rng) -> Mlp {
        Mlp {
            layers: sizes
                .windows(2)
                .map(|s| Dense::new(s[0], s[1], rng))
                .collect(),
        }
    }

    pub fn forward(&self, x: &[f32]) -> Trace {
        let mut values = vec![x.to_vec()];
        for (k, layer) in self.layers.iter().enumerate() {
            let mut y = vec![0.0; layer.outputs];
            layer.forward(&values[k], &mut y);
            if k + 1 < self.layers.len() {
                y.iter_mut().for_each(|v| *v = v.max(0.0));
            }
            values.push(y);
        }
        Trace { values }
    }

    pub fn output(&self, x: &[f32]) -> Vec<f32> {
        self.forward(x).values.pop().unwrap_or_default()
    }

    /// Adds the example's gradients to `grads`, given dL/d(output); returns dL/d(input).
    pub fn backward(&self, trace: &Trace, d_output: &[f32], grads: &mut [Dense]) -> Vec<f32> {
        let mut dy = d_output.to_vec();
        for k in (0..self.layers.len()).rev() {
            if k + 1 < self.layers.len() {
                // Through the ReLU that followed layer k.
                for (g, y) in dy.iter_mut().zip(&trace.values[k + 1]) {
                    if *y <= 0.0 {
                        *g = 0.0;
                    }
                }
            }
            let mut dx = vec![0.0; self.layers[k].inputs];
            self.layers[k].backward(&trace.values[k], &dy, &mut grads[k], &mut dx);
            dy = dx;
        }
        dy
    }

    pub fn zeroed(&self) -> Vec<Dense> {
        self.layers.iter().map(Dense::zeroed).collect()
    }
}

/// Adam (Kingma & Ba 2015) with the usual β₁ 0.9, β₂ 0.999, ε 1e-8.
pub struct Adam {
    rate: f32,
    step: i32,
    m: Vec<Dense>,
    v: Vec<Dense>,
}

const B1: f32 = 0.9;
const B2: f32 = 0.999;

impl Adam {
    pub fn new(net: &Mlp, rate: f32) -> Adam {
        Adam {
            rate,
            step: 0,
            m: net.zeroed(),
            v: net.zeroed(),
        }
    }

    /// One step along `grads`, which are sums over `examples` examples (averaged here).
    pub fn step(&mut self, net: &mut Mlp, grads: &[Dense], examples: usize) {
        self.step += 1;
        let moment = Moment {
            scale: 1.0 / examples.max(1) as f32,
            rate: self.rate,
            c1: 1.0 - B1.powi(self.step),
            c2: 1.0 - B2.powi(self.step),
        };
        for (k, layer) in net.layers.iter_mut().enumerate() {
            moment.update(
                &mut layer.w,
                &grads[k].w,
                &mut self.m[k].w,
                &mut self.v[k].w,
            );
            moment.update(
                &mut layer.b,
                &grads[k].b,
                &mut self.m[k].b,
                &mut self.v[k].b,
            );
        }
    }
}

/// One Adam step's constants: the gradient's averaging, the rate, the bias corrections.
struct Moment {
    scale: f32,
    rate: f32,
    c1: f32,
    c2: f32,
}

impl Moment {
    fn update(&self, p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32]) {
        for i in 0..p.len() {
            let g = g[i] * self.scale;
            m[i] = B1 * m[i] + (1.0 - B1) * g;
            v[i] = B2 * v[i] + (1.0 - B2) * g * g;
            p[i] -= self.rate * (m[i] / self.c1) / ((v[i] / self.c2).sqrt() + 1e-8);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// L = Σ outputs·c for a fixed c: backward's gradients equal central differences.
    #[test]
    fn backward_is_the_derivative_of_forward() {
        let mut rng = Rng::new(7);
        let net = Mlp::new(&[3, 5, 4, 2], &mut rng);
        let x = [0.3f32, -0.7, 0.2];
        let c = [0.5f32, -1.5];
        let loss = |net: &Mlp| -> f64 {
            let y = net.output(&x);
            y.iter().zip(&c).map(|(y, c)| f64::from(y * c)).sum()
        };
        let mut grads = net.zeroed();
        let dx = net.backward(&net.forward(&x), &c, &mut grads);
        let h = 1e-3f32;
        for (k, layer) in net.layers.iter().enumerate() {
            for i in 0..layer.w.len() {
                let (mut up, mut down) = (net.clone(), net.clone());
                up.layers[k].w[i] += h;
                down.layers[k].w[i] -= h;
                let numeric = (loss(&up) - loss(&down)) / (2.0 * f64::from(h));
                let analytic = f64::from(grads[k].w[i]);
                assert!(
                    (numeric - analytic).abs() < 1e-2,
                    "layer {k} weight {i}: {numeric} vs {analytic}"
                );
            }
        }
        assert_eq!(dx.len(), 3);
    }

    #[test]
    fn adam_descends_a_quadratic() {
        let mut rng = Rng::new(1);
        let mut net = Mlp::new(&[1, 1], &mut rng);
        let mut adam = Adam::new(&net, 0.05);
        // Fit y = 2x + 1 on three points.
        for _ in 0..2000 {
            let mut grads = net.zeroed();
            for x in [-1.0f32, 0.0, 1.0] {
                let trace = net.forward(&[x]);
                let y = trace.values[1][0];
                net.backward(&trace, &[2.0 * (y - (2.0 * x + 1.0))], &mut grads);
            }
            adam.step(&mut net, &grads, 3);
        }
        assert!(
            (net.layers[0].w[0] - 2.0).abs() < 1e-3,
            "{:?}",
            net.layers[0]
        );
        assert!(
            (net.layers[0].b[0] - 1.0).abs() < 1e-3,
            "{:?}",
            net.layers[0]
        );
    }
}
