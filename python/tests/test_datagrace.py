"""The Python package against the CLI it wraps: every public name, run on a small release
the installed `datagrace` command builds. Run against an installed wheel (`.ci/run`):
    pytest python/tests
"""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

import datagrace

SCHEME = "leave-one-user-out"
EPOCH = {"SOURCE_DATE_EPOCH": "1797120000"}


def run(*args, check=True):
    """The installed `datagrace` command (the wheel's console script)."""
    exe = shutil.which("datagrace")
    assert exe, "the wheel installs a `datagrace` command"
    p = subprocess.run(
        [exe, *map(str, args)],
        capture_output=True,
        text=True,
        env=dict(os.environ, **EPOCH),
    )
    if check:
        assert p.returncode == 0, p.stderr
    return p


@pytest.fixture(scope="session")
def release(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    run("synth", "--participants", "3", "--seconds", "3", root / "raw")
    run("release", root / "raw", "--version", "1.0.0", "--out", root / "releases")
    return str(root / "releases" / "datagrace-1.0.0")


@pytest.fixture(scope="session")
def users(release):
    """The release's users, in takes.parquet order."""
    return datagrace.open(release).table("takes")["user_id"].unique().to_pylist()


def predictions(release, users):
    """Each user's labels with every 5th point flipped, as one leave-one-user-out
    predictions table (each user is the test user of one fold)."""
    r = datagrace.open(release)
    parts = []
    for k in range(len(users)):
        labels = r.fold(SCHEME, k, role="test").labels
        flipped = np.arange(labels.num_rows) % 5 == 0
        label = np.where(flipped, ~labels["label"].to_numpy(zero_copy_only=False), labels["label"].to_numpy(zero_copy_only=False))
        parts.append(pa.table({"user_id": labels["user_id"].cast(pa.string()), "grid_id": labels["grid_id"], "label": label}))
    return pa.concat_tables(parts)


def cli_eval(release, path):
    return json.loads(run("eval", release, "--scheme", SCHEME, "--predictions", path, "--json").stdout)


# --- the package and its command ---------------------------------------------------


def test_the_version_is_the_cli_version():
    assert run("--version").stdout.split() == ["datagrace", datagrace.__version__]


def test_python_m_datagrace_is_the_cli_with_its_exit_codes(release):
    m = [sys.executable, "-m", "datagrace"]
    assert subprocess.run([*m, "verify", release], capture_output=True).returncode == 0
    assert subprocess.run([*m, "verify", "/nonexistent"], capture_output=True).returncode == 1
    bad = subprocess.run([*m, "no-such-command"], capture_output=True, text=True)
    assert bad.returncode == 2 and "no-such-command" in bad.stderr
    assert run("verify", "/nonexistent", check=False).returncode == 1


def test_every_public_name_is_documented():
    for name in datagrace.__all__:
        obj = getattr(datagrace, name)
        if name != "__version__":
            assert obj.__doc__, f"datagrace.{name} has no docstring"


# --- open, verify, tables ----------------------------------------------------------


def test_open_verifies_and_names_the_release(release):
    r = datagrace.open(release, expect_version="1.0.0")
    info = json.loads(run("info", release, "--json").stdout)
    assert r.version == "1.0.0"
    assert r.manifest_sha256 == info["manifest_sha256"]
    assert r.info() == info
    assert datagrace.open(release, expect_manifest=r.manifest_sha256.upper()).version == "1.0.0"


def test_tables_keep_their_units_and_descriptions(release):
    r = datagrace.open(release)
    frames = r.table("frames")
    assert frames.equals(pq.read_table(os.path.join(release, "frames.parquet")))
    field = frames.schema.field("elbow_flexion_deg")
    assert field.metadata[b"unit"] == b"deg"
    assert field.metadata[b"description"]
    assert "labels" in r.tables and "splits" in r.tables
    with pytest.raises(ValueError, match="no table `nope`"):
        r.table("nope")


def test_trusted_keys_accept_the_labs_signature_and_refuse_any_other(release, tmp_path):
    signed = tmp_path / "signed"
    shutil.copytree(release, signed)
    for name in ("lab", "other"):
        run("keygen", "--public", tmp_path / f"{name}.pub", "--secret", tmp_path / f"{name}.key", "--no-password")
    run("sign", signed, "--key", tmp_path / "lab.key")
    lab, other = tmp_path / "lab.pub", tmp_path / "other.pub"
    r = datagrace.open(signed, trusted_keys=[lab])
    assert r.version == "1.0.0"
    report = datagrace.verify(signed, trusted_keys=[other, lab])  # a key rotation: either
    assert report.ok and report.report["signature"]["status"] == "verified"
    base64_line = lab.read_text().splitlines()[1]
    assert datagrace.verify(signed, trusted_keys=[base64_line]).ok
    with pytest.raises(datagrace.VerifyError) as e:
        datagrace.open(signed, trusted_keys=[other])
    assert [f for f, _ in e.value.problems] == ["manifest.json.minisig"]
    assert "none of the trusted keys" in e.value.problems[0][1]
    # Unsigned, where a signature is asked for; and a signed release without keys.
    with pytest.raises(datagrace.VerifyError, match="not signed"):
        datagrace.open(release, trusted_keys=[lab])
    assert datagrace.verify(signed).report["signature"]["status"] == "not_checked"
    with pytest.raises(ValueError):
        datagrace.verify(signed, trusted_keys=["not a key"])


def test_a_damaged_release_raises_verify_error(release, tmp_path):
    damaged = tmp_path / "damaged"
    shutil.copytree(release, damaged)
    path = damaged / "labels.parquet"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(datagrace.VerifyError) as e:
        datagrace.open(damaged)
    assert [f for f, _ in e.value.problems] == ["labels.parquet"]
    assert "SHA-256" in e.value.problems[0][1] or "sha256" in e.value.problems[0][1].lower()
    report = datagrace.verify(damaged)
    assert not report.ok and report.problems == e.value.problems
    assert isinstance(e.value, datagrace.DatagraceError)
    assert e.value.file is None  # about the release as a whole, by its problems


def test_an_unexpected_release_raises_verify_error(release):
    with pytest.raises(datagrace.VerifyError, match="2.0.0") as e:
        datagrace.open(release, expect_version="2.0.0")
    assert e.value.problems[0][0] == "manifest.json"
    assert datagrace.verify(release).ok
    missing = datagrace.verify("/nonexistent/release")
    assert not missing.ok and missing.problems[0][0] == "manifest.json"


# --- folds -------------------------------------------------------------------------


@pytest.mark.parametrize("role", ["train", "test", None])
def test_a_fold_equals_the_export(release, tmp_path, role):
    out = tmp_path / "export"
    args = ["--role", role] if role else []
    run("export", release, "--scheme", SCHEME, "--fold", 1, *args, "--out", out)
    fold = datagrace.open(release).fold(SCHEME, 1, role=role)
    for name in ["users", "points", "labels"]:
        exported = pq.read_table(out / f"{name}.parquet")
        assert getattr(fold, name).equals(exported, check_metadata=True), name


def test_to_numpy_indexes_every_label_row(release):
    fold = datagrace.open(release).fold(SCHEME, 0)
    a = fold.to_numpy()
    labels = fold.labels
    assert a.sigma.shape == (fold.users.num_rows, len(a.items))
    assert a.theta.shape == (fold.points.num_rows, 4)
    assert len(a.label) == len(a.user_index) == len(a.point_index) == labels.num_rows
    assert [a.user_ids[i] for i in a.user_index[:: 997]] == labels["user_id"].to_pylist()[:: 997]
    np.testing.assert_array_equal(a.grid_id[a.point_index], labels["grid_id"].to_numpy())
    np.testing.assert_array_equal(a.label, labels["label"].to_numpy(zero_copy_only=False))
    assert a.is_train.all()  # role="train" by default
    sigma0 = [fold.users[f"sigma_{i}"][0].as_py() for i in a.items]
    np.testing.assert_array_equal(a.sigma[0], np.array(sigma0, dtype=float))


def test_batches_are_the_wide_export(release, tmp_path):
    out = tmp_path / "wide.parquet"
    run("export", release, "--scheme", SCHEME, "--fold", 0, "--role", "train", "--layout", "wide", "--out", out)
    wide = pq.read_table(out)
    streamed = pa.Table.from_batches(list(datagrace.open(release).fold(SCHEME, 0).batches(4096)))
    assert streamed.column_names == wide.column_names
    for name in wide.column_names:
        assert streamed[name].cast(wide[name].type).equals(wide[name]), name
    with pytest.raises(ValueError):
        next(datagrace.open(release).fold(SCHEME, 0).batches(0))


def test_torch_needs_torch(release):
    fold = datagrace.open(release).fold(SCHEME, 0)
    try:
        import torch  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="pip install torch"):
            fold.torch()
        return
    ds = fold.torch()
    x, y = ds[0]
    a = fold.to_numpy()
    assert len(ds) == len(a.label) and x.shape == (len(a.items) + 4,)
    assert float(y) == float(a.label[0])


@pytest.mark.parametrize("view", ["frames", "scores"])
@pytest.mark.parametrize("role", ["train", "test", None])
def test_frames_and_scores_of_a_fold_equal_the_export(release, tmp_path, view, role):
    out = tmp_path / f"{view}.parquet"
    args = ["--role", role] if role else []
    run("export", release, "--scheme", SCHEME, "--fold", 2, "--view", view, *args, "--out", out)
    rows = datagrace.open(release).fold(SCHEME, 2, role=role, view=view)
    assert isinstance(rows, datagrace.FoldRows)
    exported = pq.read_table(out)
    assert exported.num_rows > 0
    assert rows.table.equals(exported, check_metadata=True)
    with pytest.raises(ValueError, match="one of classification, frames, scores"):
        datagrace.open(release).fold(SCHEME, 2, view="points")


def test_release_and_fold_show_a_card_in_a_notebook(release):
    r = datagrace.open(release)
    card = r._repr_html_()
    assert r.version in card and r.manifest_sha256 in card and "11" in card
    fold = r.fold(SCHEME, 0, role=None)
    card = fold._repr_html_()
    test_user = [u for u, role in zip(fold.users["user_id"].to_pylist(), fold.users["role"].to_pylist()) if role == "test"]
    assert len(test_user) == 1 and test_user[0] in card
    assert f"{fold.labels.num_rows:,}" in card


def test_a_fold_refuses_what_export_refuses(release):
    r = datagrace.open(release)
    with pytest.raises(ValueError, match="scheme `nope`"):
        r.fold("nope", 0)
    with pytest.raises(ValueError, match="no fold 10000"):
        r.fold(SCHEME, 10_000)
    with pytest.raises(ValueError, match="seed"):
        r.fold("benchmark", 0)


# --- evaluate ----------------------------------------------------------------------


def test_evaluate_equals_the_cli_for_every_kind_of_input(release, users, tmp_path):
    table = predictions(release, users)
    path = tmp_path / "predictions.parquet"
    pq.write_table(table, path)
    expected = cli_eval(release, path)
    assert 0 < expected["mean"] < 1
    import duckdb
    import polars as pl

    inputs = {
        "path": path,
        "pyarrow": table,
        "reader": pa.RecordBatchReader.from_batches(table.schema, table.to_batches(max_chunksize=1000)),
        "pandas": table.to_pandas(),
        "pandas categorical": table.to_pandas().astype({"user_id": "category"}),
        "polars": pl.from_arrow(table),
        "polars categorical": pl.from_arrow(table).with_columns(pl.col("user_id").cast(pl.Categorical)),
        "duckdb relation": duckdb.connect().from_arrow(table),
    }
    for kind, source in inputs.items():
        got = datagrace.evaluate(datagrace.open(release), SCHEME, source)
        warnings = got.pop("warnings", None), expected.get("warnings")
        assert {k: v for k, v in got.items() if k != "release"} == {
            k: v for k, v in expected.items() if k not in ("release", "warnings")
        }, kind
        assert warnings[0] is not None


def test_evaluate_takes_probabilities_and_a_threshold(release, users):
    table = predictions(release, users)
    p = pa.table({"user_id": table["user_id"], "grid_id": table["grid_id"], "probability": pc.if_else(table["label"], 0.7, 0.2)})
    at_half = datagrace.evaluate(release, SCHEME, p)
    above_all = datagrace.evaluate(release, SCHEME, p, threshold=0.9)
    assert at_half["mean"] == datagrace.evaluate(release, SCHEME, table)["mean"]
    assert above_all["mean"] != at_half["mean"]


def test_evaluate_refuses_what_eval_refuses(release, users):
    table = predictions(release, users)
    bad = table.set_column(2, "label", pa.array([2] + [0] * (table.num_rows - 1), pa.int8()))
    with pytest.raises(datagrace.PredictionError, match="row 1") as e:
        datagrace.evaluate(release, SCHEME, bad)
    assert "label" in str(e.value)
    assert (e.value.row, e.value.column, e.value.line) == (1, "label", None)
    assert e.value.file is not None
    unknown = table.set_column(0, "user_id", pa.array(["P99-C9"] * table.num_rows))
    with pytest.raises(datagrace.PredictionError, match="P99-C9"):
        datagrace.evaluate(release, SCHEME, unknown)
    with pytest.raises(datagrace.PredictionError, match="no `grid_id` column"):
        datagrace.evaluate(release, SCHEME, table.drop(["grid_id"]))
    with pytest.raises(ValueError, match="threshold"):
        datagrace.evaluate(release, SCHEME, table, threshold=2)
    with pytest.raises(TypeError, match="__arrow_c_stream__"):
        datagrace.evaluate(release, SCHEME, [1, 2, 3])


def test_evaluate_reads_the_release_named_in_the_stream_metadata(release, users):
    table = predictions(release, users)
    r = datagrace.open(release)
    named = {"datagrace.dataset_id": "datagrace", "datagrace.release_version": r.version}
    ours = table.replace_schema_metadata({**named, "datagrace.manifest_sha256": r.manifest_sha256})
    assert datagrace.evaluate(r, SCHEME, ours)["warnings"] == []
    assert datagrace.evaluate(r, SCHEME, table)["warnings"]  # names no release
    other = table.replace_schema_metadata({**named, "datagrace.manifest_sha256": "0" * 64})
    with pytest.raises(datagrace.PredictionError, match="predict again for this release"):
        datagrace.evaluate(r, SCHEME, other)
