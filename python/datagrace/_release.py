"""Releases and folds: `open`, `verify`, `Release`, `Fold`."""

from __future__ import annotations

import builtins
import html
import json
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Iterator, List, Optional, Sequence, Tuple, Union

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from . import _native
from ._native import DatagraceError

if TYPE_CHECKING:  # pragma: no cover
    import torch.utils.data

PathLike = Union[str, "os.PathLike[str]"]



def _read_stream(stream: Any) -> pa.Table:
    """A table from an object with ``__arrow_c_stream__``."""
    return pa.RecordBatchReader.from_stream(stream).read_all()


class VerifyError(DatagraceError):
    """The release fails `datagrace verify`: damaged, incomplete, or not the one expected.

    ``problems`` lists ``(file, message)`` pairs, the file relative to the release.
    """

    def __init__(self, message: str, problems: List[Tuple[str, str]]):
        super().__init__(message)
        self.problems = problems


@dataclass(frozen=True)
class VerifyReport:
    """What `datagrace verify --json` reports: ``ok`` when ``problems`` is empty."""

    ok: bool
    #: ``(file, message)`` per problem, the file relative to the release.
    problems: List[Tuple[str, str]]
    version: Optional[str]
    manifest_sha256: Optional[str]
    #: The whole report, as `datagrace verify --json` prints it.
    report: dict


def verify(
    path: PathLike,
    expect_version: Optional[str] = None,
    expect_manifest: Optional[str] = None,
    trusted_keys: Optional[Sequence[Union[str, "os.PathLike[str]"]]] = None,
) -> VerifyReport:
    """Checks a release as `datagrace verify` does: every file against manifest.json
    (SHA-256, size, rows, schema), no unlisted files, the splits' leakage proof, and, when
    given, the version and manifest SHA-256 a job pins and that manifest.json.minisig is a
    signature by one of ``trusted_keys`` (minisign public key files, or their base64
    lines). Never raises for a bad release: a release whose manifest cannot be read is one
    problem on manifest.json. A key that cannot be read raises ``ValueError``."""
    keys = [os.fspath(k) for k in (trusted_keys or [])]
    try:
        report = json.loads(
            _native.verify(os.fspath(path), expect_version, expect_manifest, keys)
        )
    except DatagraceError as e:
        problem = ("manifest.json", str(e))
        return VerifyReport(False, [problem], None, None, {"problems": [problem]})
    problems = [(p["file"], p["message"]) for p in report["problems"]]
    return VerifyReport(
        ok=not problems,
        problems=problems,
        version=report.get("version"),
        manifest_sha256=report.get("manifest_sha256"),
        report=report,
    )


def open(  # noqa: A001 - the API's name, as `datagrace.open`
    path: PathLike,
    expect_version: Optional[str] = None,
    expect_manifest: Optional[str] = None,
    trusted_keys: Optional[Sequence[Union[str, "os.PathLike[str]"]]] = None,
) -> "Release":
    """Opens a release after verifying it; raises `VerifyError` (with ``.problems``) for a
    damaged release, one that is not the expected version or manifest, or, with
    ``trusted_keys``, one not signed by any of them."""
    report = verify(path, expect_version, expect_manifest, trusted_keys)
    if not report.ok:
        first = report.problems[0]
        raise VerifyError(
            f"{os.fspath(path)}: the release fails verify "
            f"({len(report.problems)} problem(s); first: {first[0]}: {first[1]})",
            report.problems,
        )
    return Release(path, report)


class Release:
    """A verified release. Tables are read from the files verify checked."""

    def __init__(self, path: PathLike, report: VerifyReport):
        self.path: str = os.fspath(path)
        #: The release's version, X.Y.Z.
        self.version: str = report.version or ""
        #: SHA-256 of manifest.json: names the release exactly.
        self.manifest_sha256: str = report.manifest_sha256 or ""
        with builtins.open(os.path.join(self.path, "manifest.json"), "rb") as f:
            manifest = json.load(f)
        self._tables = sorted(
            e["path"][: -len(".parquet")]
            for e in manifest["files"]
            if e.get("rows") is not None and e["path"].endswith(".parquet")
        )

    def __repr__(self) -> str:
        return f"<datagrace.Release {self.version} at {self.path!r}>"

    @property
    def tables(self) -> List[str]:
        """The names of the release's tables (`table` takes them)."""
        return list(self._tables)

    def info(self) -> dict:
        """What `datagrace info --json` prints: version, tables, users by condition, QC
        and kappa headlines."""
        return json.loads(_native.info(self.path))

    def table(self, name: str) -> pa.Table:
        """A release table (``"takes"``, ``"frames"``, ``"labels"``, …) as a pyarrow Table,
        every field's unit and description kept as field metadata."""
        if name not in self._tables:
            raise ValueError(
                f"the release has no table `{name}`; its tables: {', '.join(self._tables)}"
            )
        return pq.read_table(os.path.join(self.path, f"{name}.parquet"), memory_map=True)

    def fold(
        self,
        scheme: str,
        fold: int,
        seed: Optional[int] = None,
        role: Optional[str] = "train",
        view: str = "classification",
    ) -> "Union[Fold, FoldRows]":
        """One fold of a split scheme (docs/splits.md): ``role`` is ``"train"``,
        ``"test"`` or None for both; seeded schemes (``benchmark``) need ``seed``.
        ``view="classification"`` gives a `Fold`, the classification set as `datagrace
        export --layout normalized` writes it; ``"frames"`` or ``"scores"`` a `FoldRows`,
        the fold's users' rows of that table as `datagrace export --view` writes them."""
        if view == "classification":
            return Fold(self, scheme, fold, seed, role)
        if view in ("frames", "scores"):
            return FoldRows(self, scheme, fold, seed, role, view)
        raise ValueError(f"view `{view}`: one of classification, frames, scores")

    def _repr_html_(self) -> str:
        info = self.info()
        users = info.get("users", "?")
        return _card(
            f"datagrace release {html.escape(self.version)}",
            [
                ("path", self.path),
                ("manifest SHA-256", self.manifest_sha256),
                ("verify", "passed: checksums, schemas and the splits' leakage proof"),
                ("users", users if not isinstance(users, dict) else sum(users.values())),
                ("tables", ", ".join(self._tables)),
            ],
        )


class Fold:
    """One fold's classification set [σ_u; θ] → label, normalized as `datagrace export`
    writes it: ``users`` (role and σ per user), ``points`` (θ per Θ_union point) and
    ``labels`` (one row per user and point). The native core reads them from the verified
    release and hands them over as Arrow streams (the C stream interface): no file is
    written, and no row is converted in Python."""

    def __init__(
        self,
        release: Release,
        scheme: str,
        fold: int,
        seed: Optional[int],
        role: Optional[str],
    ):
        self.release = release
        self.scheme, self.fold, self.seed, self.role = scheme, fold, seed, role
        self._tables = _native.open_fold(release.path, scheme, fold, seed, role)
        self._users: Optional[pa.Table] = None
        self._points: Optional[pa.Table] = None

    def __repr__(self) -> str:
        seed = "" if self.seed is None else f", seed {self.seed}"
        return f"<datagrace.Fold {self.scheme} {self.fold}{seed}, role {self.role}>"

    def _repr_html_(self) -> str:
        users = self.users
        roles = users["role"].to_pylist()
        ids = users["user_id"].to_pylist()
        listed = lambda role: ", ".join(u for u, r in zip(ids, roles) if r == role) or "none"
        labels = self._tables.label_indices().rows
        return _card(
            f"datagrace fold {html.escape(self.scheme)} {self.fold}",
            [
                ("release", f"{self.release.version} ({self.release.manifest_sha256[:12]}…), verified"),
                ("seed", "none" if self.seed is None else self.seed),
                ("role", self.role or "train and test"),
                ("Θ_union points", self.points.num_rows),
                ("label rows", f"{labels:,}"),
                ("train users", listed("train")),
                ("test users", listed("test")),
            ],
        )

    @property
    def users(self) -> pa.Table:
        """users.parquet of the export: user_id, role, participant_id, condition_id,
        sigma_<item>…"""
        if self._users is None:
            self._users = _read_stream(self._tables.users())
        return self._users

    @property
    def points(self) -> pa.Table:
        """points.parquet of the export: grid_id and the four joint angles of each
        Θ_union point."""
        if self._points is None:
            self._points = _read_stream(self._tables.points())
        return self._points

    @property
    def labels(self) -> pa.Table:
        """labels.parquet of the export: user_id, grid_id, label, one row per user and
        point (read again at each access: it is the large one)."""
        return _read_stream(self._tables.labels())

    def to_numpy(self) -> "FoldArrays":
        """The fold as numpy arrays (docs/researchers.md): σ per user, θ per point, and per
        label row the indices of its user and point and the label. The label rows stream
        from the native core batch by batch into arrays allocated once."""
        users, points = self.users, self.points
        items = [c for c in users.column_names if c.startswith("sigma_")]
        sigma = np.column_stack(
            [users[c].to_numpy(zero_copy_only=False) for c in items]
        ).astype(np.float64)
        dofs = points.column_names[1:]
        theta = np.column_stack([points[c].to_numpy() for c in dofs])
        stream = self._tables.label_indices()
        rows = stream.rows
        user_index = np.empty(rows, dtype=np.int32)
        point_index = np.empty(rows, dtype=np.int32)
        label = np.empty(rows, dtype=np.int8)
        start = 0
        for batch in pa.RecordBatchReader.from_stream(stream):
            end = start + batch.num_rows
            user_index[start:end] = batch.column(0).to_numpy()
            point_index[start:end] = batch.column(1).to_numpy()
            label[start:end] = batch.column(2).to_numpy(zero_copy_only=False)
            start = end
        if start != rows:
            raise DatagraceError(f"the fold's labels stream held {start} rows, not {rows}")
        return FoldArrays(
            user_ids=users["user_id"].to_pylist(),
            is_train=np.array([r == "train" for r in users["role"].to_pylist()]),
            items=[c[len("sigma_") :] for c in items],
            sigma=sigma,
            dofs=dofs,
            grid_id=points["grid_id"].to_numpy(),
            theta=theta,
            user_index=user_index,
            point_index=point_index,
            label=label,
        )

    def batches(self, size: int = 1 << 16) -> Iterator[pa.RecordBatch]:
        """The fold's rows as `datagrace export --layout wide` lays them out (user_id,
        role, grid_id, sigma_<item>…, θ…, label), ``size`` rows at a time: a fold larger
        than memory streams through."""
        if size < 1:
            raise ValueError(f"batch size {size} is not a positive number of rows")
        users, points = self.users, self.points
        items = [c for c in users.column_names if c.startswith("sigma_")]
        per_user = ["user_id", "role", *items]
        theta = {c: points[c].combine_chunks() for c in points.column_names[1:]}
        grid_id = points["grid_id"].combine_chunks()
        # Every batch of the stream is one user's rows: its user columns (user_id, role,
        # σ) are that user's values repeated, built once per user and sliced.
        names = ["user_id", "role", "grid_id", *items, *theta, "label"]
        repeated: dict = {}
        for whole in pa.RecordBatchReader.from_stream(self._tables.label_indices()):
            if whole.num_rows == 0:
                continue
            user = whole.column(0)[0].as_py()
            if user not in repeated:
                n = min(size, whole.num_rows)
                repeated = {user: {c: pa.repeat(users[c][user], n) for c in per_user}}
            constant = repeated[user]
            for start in range(0, whole.num_rows, size):
                batch = whole.slice(start, size)
                n, p = batch.num_rows, batch.column(1)
                first, last = p[0].as_py(), p[n - 1].as_py()
                # A user's point indices ascend without repeats: when they span n, they
                # are first…last, and the points' columns are sliced, not gathered.
                pick = (lambda a: a.slice(first, n)) if last - first == n - 1 else (lambda a: a.take(p))
                columns = [constant["user_id"].slice(0, n), constant["role"].slice(0, n), pick(grid_id)]
                columns += [constant[c].slice(0, n) for c in items]
                columns += [pick(a) for a in theta.values()]
                columns.append(batch.column(2))
                yield pa.RecordBatch.from_arrays(columns, names=names)

    def torch(self) -> "torch.utils.data.Dataset":
        """A ``torch.utils.data.Dataset`` of (x, y): x = [σ_u; θ] as float32, y the label
        as float32. Needs torch."""
        try:
            import torch
        except ImportError as e:
            raise ImportError(
                "Fold.torch() needs PyTorch: pip install torch (or use Fold.to_numpy())"
            ) from e
        return _torch_dataset(self.to_numpy(), torch)


class FoldRows:
    """One fold's users' rows of the frames or scores table, as `datagrace export --view
    frames|scores` writes them (each row with its user's role in the fold)."""

    def __init__(
        self,
        release: Release,
        scheme: str,
        fold: int,
        seed: Optional[int],
        role: Optional[str],
        view: str,
    ):
        self.release = release
        self.scheme, self.fold, self.seed, self.role, self.view = scheme, fold, seed, role, view
        self._tables = _native.open_fold(release.path, scheme, fold, seed, role, view)
        self._table: Optional[pa.Table] = None

    def __repr__(self) -> str:
        seed = "" if self.seed is None else f", seed {self.seed}"
        return f"<datagrace.FoldRows {self.view} of {self.scheme} {self.fold}{seed}, role {self.role}>"

    @property
    def table(self) -> pa.Table:
        """The rows as a pyarrow Table, every field's unit and description kept (read
        from the release once)."""
        if self._table is None:
            self._table = _read_stream(self._tables.rows())
        return self._table

    def to_pandas(self) -> Any:
        """The rows as a pandas DataFrame (needs pandas)."""
        return self.table.to_pandas()


def _card(title: str, rows: List[Tuple[str, Any]]) -> str:
    """A notebook's short HTML card: a title and a two-column table."""
    cells = "".join(
        f"<tr><th style='text-align:left;padding-right:1em'>{html.escape(k)}</th>"
        f"<td style='text-align:left'>{html.escape(str(v))}</td></tr>"
        for k, v in rows
    )
    return f"<div><strong>{title}</strong><table>{cells}</table></div>"


@dataclass(frozen=True)
class FoldArrays:
    """A fold as numpy arrays. Row r of the classification set is user
    ``user_index[r]`` at point ``point_index[r]``: x = [sigma[user_index[r]];
    theta[point_index[r]]], y = label[r]."""

    #: The fold's users, in users.parquet order.
    user_ids: List[str]
    #: Per user: is it a training user of the fold.
    is_train: np.ndarray
    #: The σ item ids, in σ order.
    items: List[str]
    #: users × items, float64 (score over item maximum, in [0, 1]; NaN when unscored).
    sigma: np.ndarray
    #: The four joint-angle columns, in θ order.
    dofs: List[str]
    #: Per Θ_union point, its grid id.
    grid_id: np.ndarray
    #: points × 4, float64, degrees.
    theta: np.ndarray
    #: Per label row, int32.
    user_index: np.ndarray
    #: Per label row, int32.
    point_index: np.ndarray
    #: Per label row, int8: 1 inside the user's fROM, 0 outside.
    label: np.ndarray


def _torch_dataset(arrays: FoldArrays, torch: Any) -> Any:
    """A map-style ``torch.utils.data.Dataset`` over `FoldArrays` (built by `Fold.torch`)."""

    class FoldDataset(torch.utils.data.Dataset):
        def __len__(self) -> int:
            return len(arrays.label)

        def __getitem__(self, r: int) -> Tuple[Any, Any]:
            a = arrays
            x = np.concatenate([a.sigma[a.user_index[r]], a.theta[a.point_index[r]]])
            return torch.from_numpy(x.astype(np.float32)), torch.tensor(float(a.label[r]))

    return FoldDataset()
