//! The 40⁴ grid's evaluation alone, without the Parquet write `from grid` adds: loads a
//! model (`datagrace from fit` JSON), evaluates it on the mesh `repeat` times and prints
//! the fastest wall time as JSON. scripts/interop/svm_vs_sklearn.py sets it beside
//! scikit-learn's `decision_function` on the same mesh.
//!
//! usage: grid_eval MODEL.json MIN,..(4) MAX,..(4) STEPS REPEAT

use datasets::fits::model::FromModel;
use from::grid::Mesh;
use std::path::Path;
use std::time::Instant;

fn corner(text: &str) -> [f64; 4] {
    let v: Vec<f64> = text
        .split(',')
        .map(|x| x.parse().expect("a corner is 4 comma-separated numbers"))
        .collect();
    v.try_into().expect("a corner has 4 numbers")
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let [_, model, min, max, steps, repeat] = &args[..] else {
        eprintln!("usage: grid_eval MODEL.json MIN MAX STEPS REPEAT");
        std::process::exit(2);
    };
    let model = FromModel::load(Path::new(model)).expect("a model written by `from fit`");
    let mesh = Mesh {
        min: corner(min),
        max: corner(max),
        steps: steps.parse().expect("STEPS is a number"),
    };
    let mut best = f64::INFINITY;
    let mut inside = 0;
    for _ in 0..repeat.parse::<usize>().expect("REPEAT is a number") {
        let t0 = Instant::now();
        let decision = model.grid(&mesh);
        best = best.min(t0.elapsed().as_secs_f64());
        inside = decision.iter().filter(|&&v| v > 0.0).count();
    }
    println!(
        "{{\"points\": {}, \"inside\": {inside}, \"seconds\": {best}}}",
        mesh.len()
    );
}
