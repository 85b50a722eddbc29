#!/usr/bin/env python3
"""The GRACE model on the paper's full schedule, datagrace beside a JAX peer, in one run.

The peer is the same model as `datagrace baseline --method grace` (docs/researchers.md,
"The GRACE model"), written as a JAX user would: the score autoencoder (σ → 16 → k = 4 →
16 → σ̂, MSE plus the contrastive term over every pair, 500 full-batch Adam steps at
1e-3), then the classifier F([z; θ]) (8 → 16 → 16 → 1, ReLU, binary cross-entropy on the
sigmoid, He-uniform weights and zero biases, Adam at 5e-4, batch 4096), each epoch every
Θ_union point of every training user once in a fresh random order, an epoch one `jax.jit`
compiled `lax.scan` over its batches (on the CPU; XLA's own threads). The order is numpy's
`Generator.permutation`, as a data loader makes it: `jax.random.permutation` of the
35 M draws takes 50 s on this machine's CPU, 17× numpy's 2.9 s, and would dominate.

Both train the benchmark fold (`--scheme benchmark --seed 0`, fold 0); both sets of
predictions are scored by `datagrace eval`, so the two models are seen to be the same
model. Times: datagrace's epoch is the difference of an E-epoch and a 1-epoch run over
E − 1 (its process does not time itself); JAX's epochs are timed one by one, the first
(which compiles) apart. wall, CPU and peak RSS of each datagrace process from wait4.

usage:
  bench_grace.py DATAGRACE_BIN RELEASE WORK [--epochs 10] [--json ROWS] [--details OUT]

Needs scripts/requirements-grace.txt (jax, optax) beside scripts/requirements.txt.
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

HIDDEN, LATENT, MARGIN = 16, 4, 1.0
AUTOENCODER_STEPS, AUTOENCODER_RATE = 500, 1e-3
RATE, BATCH, DEGREES = 5e-4, 4096, 180.0


def timed(cmd):
    start = time.perf_counter()
    proc = subprocess.Popen([str(c) for c in cmd], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    out, err = proc.stdout.read(), proc.stderr.read()
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{' '.join(map(str, cmd))} failed:\n{err}")
    return out, {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime,
                 "peak_rss_mb": usage.ru_maxrss / 1024}


def nmcc(binary, release, predictions):
    out, _ = timed([binary, "eval", release, "--scheme", "benchmark", "--seed", "0",
                    "--predictions", predictions, "--json"])
    return json.loads(out)["mean"]


def datagrace_side(binary, release, work, epochs):
    runs = {}
    for e in sorted({1, epochs}):
        out = work / f"datagrace-{e}.parquet"
        _, cost = timed([binary, "baseline", release, "--scheme", "benchmark", "--seed", "0",
                         "--method", "grace", "--epochs", e, "--out", out, "--force"])
        runs[e] = {**cost, "nmcc": nmcc(binary, release, out)}
        print(f"datagrace, {e} epoch(s): {cost['wall_s']:.1f} s, {cost['cpu_s']:.1f} CPU-s, "
              f"{cost['peak_rss_mb']:.0f} MB, nMCC {runs[e]['nmcc']:.4f}", file=sys.stderr)
    per_epoch = ((runs[epochs]["wall_s"] - runs[1]["wall_s"]) / (epochs - 1)
                 if epochs > 1 else runs[1]["wall_s"])
    return {"runs": runs, "epoch_wall_s": per_epoch}


def read_fold(release):
    """The benchmark fold: its training users' σ, conditions and labels, Θ_union's θ."""
    grid = pq.read_table(release / "grid.parquet").to_pandas()
    dofs = [c for c in grid.columns if c not in ("grid_id", "in_union")]
    union = grid[grid["in_union"]].sort_values("grid_id")
    theta = (union[dofs].to_numpy(np.float64) / DEGREES).astype(np.float32)
    position = {g: i for i, g in enumerate(union["grid_id"].to_numpy())}
    splits = pq.read_table(release / "splits.parquet").to_pandas()
    test = splits[(splits.scheme == "benchmark") & (splits.seed == 0) & (splits.fold == 0)]
    scores = pq.read_table(release / "score_vectors.parquet").to_pandas()
    users = sorted(scores.user_id.unique())
    train = [u for u in users if u not in set(test.user_id)]
    items = scores.position.max() + 1
    sigma = {u: np.full(items, np.nan) for u in users}
    for u, p, s in zip(scores.user_id, scores.position, scores.sigma):
        sigma[u][p] = s
    condition = dict(zip(scores.user_id, scores.condition_id))
    labels = pq.read_table(release / "labels.parquet").to_pandas()
    labels = labels[labels.user_id.isin(train)]
    y = np.zeros((len(train), len(theta)), np.float32)
    row = {u: i for i, u in enumerate(train)}
    y[labels.user_id.map(row).to_numpy(), labels.grid_id.map(position).to_numpy()] = \
        labels.label.to_numpy(np.float32)
    return {"theta": theta, "grid_ids": union["grid_id"].to_numpy(), "train": train,
            "test": sorted(test.user_id), "sigma": sigma, "condition": condition, "y": y}


def jax_side(fold, epochs, out):
    import jax
    import jax.numpy as jnp
    import optax

    key = jax.random.PRNGKey(0)

    def dense(key, inputs, outputs):
        limit = np.sqrt(6.0 / inputs)
        return {"w": jax.random.uniform(key, (inputs, outputs), jnp.float32, -limit, limit),
                "b": jnp.zeros(outputs, jnp.float32)}

    def mlp(key, sizes):
        keys = jax.random.split(key, len(sizes) - 1)
        return [dense(k, a, b) for k, a, b in zip(keys, sizes, sizes[1:])]

    def apply(layers, x):
        for layer in layers[:-1]:
            x = jax.nn.relu(x @ layer["w"] + layer["b"])
        return x @ layers[-1]["w"] + layers[-1]["b"]

    # The autoencoder: missing σ values are the training users' means.
    s_train = np.stack([fold["sigma"][u] for u in fold["train"]])
    means = np.nan_to_num(np.nanmean(s_train, axis=0))
    complete = lambda s: np.where(np.isnan(s), means, s).astype(np.float32)
    sigma = jnp.asarray(np.stack([complete(fold["sigma"][u]) for u in fold["train"]]))
    cond = np.array([fold["condition"][u] for u in fold["train"]])
    same = jnp.asarray(cond[:, None] == cond[None, :])
    upper = jnp.asarray(np.triu(np.ones((len(cond), len(cond)), bool), 1))
    pairs = max(int(upper.sum()), 1)
    items = sigma.shape[1]
    k1, k2, k3 = jax.random.split(key, 3)
    ae = {"enc": mlp(k1, [items, HIDDEN, LATENT]), "dec": mlp(k2, [LATENT, HIDDEN, items])}

    def ae_loss(p):
        z = apply(p["enc"], sigma)
        mse = jnp.mean((apply(p["dec"], z) - sigma) ** 2)
        d2 = jnp.sum((z[:, None, :] - z[None, :, :]) ** 2, -1)
        # As datagrace: a pair at distance 0 of different conditions pushes nowhere.
        apart = d2 > 0
        d = jnp.sqrt(jnp.where(apart, d2, 1.0))
        push = jnp.where(apart, jnp.maximum(MARGIN - d, 0.0) ** 2, MARGIN ** 2)
        term = jnp.where(same, d2, push)
        return mse + jnp.sum(jnp.where(upper, term, 0.0)) / pairs

    ae_opt = optax.adam(AUTOENCODER_RATE)

    @jax.jit
    def ae_step(p, s):
        g = jax.grad(ae_loss)(p)
        u, s = ae_opt.update(g, s, p)
        return optax.apply_updates(p, u), s

    start = time.perf_counter()
    s = ae_opt.init(ae)
    for _ in range(AUTOENCODER_STEPS):
        ae, s = ae_step(ae, s)
    z_train = apply(ae["enc"], sigma).block_until_ready()
    autoencoder_s = time.perf_counter() - start

    theta = jnp.asarray(fold["theta"])
    y = jnp.asarray(fold["y"])
    points = theta.shape[0]
    n = len(fold["train"]) * points
    net = mlp(k3, [LATENT + 4, HIDDEN, HIDDEN, 1])
    opt = optax.adam(RATE)
    state = opt.init(net)

    # The data are arguments, not constants closed over: XLA folds constants into the
    # program, which made an epoch 10× slower.
    def loss(p, idx, data):
        z, theta, y = data
        u, q = idx // points, idx % points
        x = jnp.concatenate([z[u], theta[q]], axis=1)
        logit = apply(p, x)[:, 0]
        return jnp.mean(optax.sigmoid_binary_cross_entropy(logit, y[u, q]))

    def step(carry, idx, data):
        p, s = carry
        g = jax.grad(loss)(p, idx, data)
        u, s = opt.update(g, s, p)
        return (optax.apply_updates(p, u), s), None

    @jax.jit
    def full_batches(p, s, order, data):
        (p, s), _ = jax.lax.scan(lambda c, i: step(c, i, data), (p, s), order)
        return p, s

    last_batch = jax.jit(lambda p, s, idx, data: step((p, s), idx, data)[0])
    data = (z_train, theta, y)
    full = n // BATCH
    epoch_s = []
    orders = np.random.default_rng(0)
    for e in range(epochs):
        start = time.perf_counter()
        order = jnp.asarray(orders.permutation(n).astype(np.int32))
        net, state = full_batches(net, state, order[: full * BATCH].reshape(full, BATCH), data)
        if n % BATCH:
            net, state = last_batch(net, state, order[full * BATCH:], data)
        jax.block_until_ready(net)
        epoch_s.append(time.perf_counter() - start)
        print(f"jax epoch {e + 1}: {epoch_s[-1]:.1f} s", file=sys.stderr)

    ids, users, probability = [], [], []
    predict = jax.jit(lambda p, z, theta: jax.nn.sigmoid(apply(p, jnp.concatenate(
        [jnp.broadcast_to(z, (points, LATENT)), theta], axis=1))[:, 0]))
    for u in fold["test"]:
        z = apply(ae["enc"], jnp.asarray(complete(fold["sigma"][u]))[None, :])
        probability.append(np.asarray(predict(net, z, theta)))
        ids.append(fold["grid_ids"])
        users += [u] * points
    pq.write_table(pa.table({"user_id": users, "grid_id": np.concatenate(ids).astype(np.uint32),
                             "probability": np.concatenate(probability)}), out)
    return {"autoencoder_s": autoencoder_s, "epoch_s": epoch_s,
            "threads": os.cpu_count(), "jax": jax.__version__}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("release", type=Path)
    ap.add_argument("work", type=Path)
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--json", type=Path, help="the table's rows, for scripts/bench")
    ap.add_argument("--details", type=Path, help="every time measured")
    a = ap.parse_args()
    a.work.mkdir(parents=True, exist_ok=True)
    ours = datagrace_side(a.binary, a.release, a.work, a.epochs)
    before = resource.getrusage(resource.RUSAGE_SELF)
    fold = read_fold(a.release)
    peer_out = a.work / "jax.parquet"
    start = time.perf_counter()
    peer = jax_side(fold, a.epochs, peer_out)
    peer["wall_s"] = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_SELF)
    peer["cpu_s"] = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    peer["peak_rss_mb"] = after.ru_maxrss / 1024
    peer["nmcc"] = nmcc(a.binary, a.release, peer_out)
    steady = peer["epoch_s"][1:] or peer["epoch_s"]
    peer["epoch_wall_s"] = sum(steady) / len(steady)
    mine = ours["runs"][a.epochs]
    print(f"| GRACE, benchmark fold, {a.epochs} epochs, every Θ_union point "
          f"({len(fold['train'])} users × {len(fold['theta']):,}) | "
          f"{mine['wall_s']:.1f} s ({ours['epoch_wall_s']:.2f} s/epoch), nMCC {mine['nmcc']:.4f} | "
          f"JAX {peer['wall_s']:.1f} s ({peer['epoch_wall_s']:.2f} s/epoch), "
          f"nMCC {peer['nmcc']:.4f} | {peer['epoch_wall_s'] / ours['epoch_wall_s']:.2f}× |")
    if a.json:
        rows = [{"benchmark": f"GRACE, benchmark fold, every Θ_union point, {a.epochs} epochs",
                 "measure": "wall time (nMCC)",
                 "ours": f"{mine['wall_s']:.1f} s ({mine['nmcc']:.4f})",
                 "peer_name": f"JAX {peer['jax']}",
                 "peer": f"{peer['wall_s']:.1f} s ({peer['nmcc']:.4f})",
                 "ratio": peer["wall_s"] / mine["wall_s"]},
                {"benchmark": "GRACE, one epoch", "measure": "wall time",
                 "ours": f"{ours['epoch_wall_s']:.2f} s", "peer_name": "JAX, after its first",
                 "peer": f"{peer['epoch_wall_s']:.2f} s",
                 "ratio": peer["epoch_wall_s"] / ours["epoch_wall_s"]}]
        a.json.write_text(json.dumps(rows, indent=2))
    if a.details:
        a.details.write_text(json.dumps({"datagrace": ours, "jax": peer}, indent=2))


if __name__ == "__main__":
    main()
