#!/usr/bin/env python3
"""The deploy files, checked and run (docs/scaling.md).

deploy/k8s/release-job.yaml: every field of every object is checked against the
Kubernetes API's own types (the `kubernetes` client's models, generated from the
OpenAPI spec: an unknown or misspelt field, a list where an object belongs, fails),
then its structure (three Indexed Jobs, fit, mesh and labels, each with N = completions =
DATAGRACE_SHARDS, a merge Job, one shared volume, the same VERSION and SOURCE_DATE_EPOCH).
Then the Jobs' shell commands run here in order: N background processes with
JOB_COMPLETION_INDEX = 0..N-1 for each Indexed Job, then the merge, on /data mapped to a
temporary directory.

deploy/slurm/release.sbatch: its logic runs here as Slurm would run it: N background fit
tasks with SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT, N mesh tasks
(DATAGRACE_PHASE=mesh), N labels tasks (DATAGRACE_PHASE=labels), then the merge.

With --image, the Kubernetes Jobs' commands run a second time in that image (built from
deploy/container/Containerfile), as user 10001 with no network and /data a volume: the
image the manifest names, doing the manifest's work. PODMAN overrides the podman command
line (CI: `podman --runtime runc`, as crun cannot run in this machine's cgroups).

Every release must equal tests/golden/release-1.0.0.sha256 byte for byte.

usage: deploy_check.py DATAGRACE_BINARY [--image IMAGE]
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import kubernetes.client as k8s
import yaml

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = (ROOT / "tests/golden/release-1.0.0.sha256").read_text()
SHARDS = 3
PHASES = ["fit", "mesh", "labels"]
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def model_of(kind):
    return getattr(k8s, f"V1{kind}")


def check_fields(value, type_name, where):
    """Every key of `value` is a field of the Kubernetes type `type_name`, recursively."""
    if type_name.lower().startswith("list["):
        check(isinstance(value, list), f"{where} is a list")
        for i, item in enumerate(value or []):
            check_fields(item, type_name[5:-1], f"{where}[{i}]")
        return
    if type_name.lower().startswith("dict"):
        check(isinstance(value, dict), f"{where} is a map")
        for key, item in (value or {}).items():
            check(isinstance(key, str) and isinstance(item, str), f"{where}.{key} is text")
        return
    primitive = {"str": str, "int": int, "bool": bool, "float": (int, float), "object": object}
    if type_name in primitive:
        check(isinstance(value, primitive[type_name]), f"{where} is {type_name}")
        return
    model = getattr(k8s, type_name)
    fields = {json: attr for attr, json in model.attribute_map.items()}
    if not isinstance(value, dict):
        check(False, f"{where} is an object ({type_name})")
        return
    for key, item in value.items():
        if key not in fields:
            check(False, f"{where}.{key} is a field of {type_name}")
            continue
        check_fields(item, model.openapi_types[fields[key]], f"{where}.{key}")


def container_env(job):
    container = job["spec"]["template"]["spec"]["containers"][0]
    return {e["name"]: e["value"] for e in container.get("env", [])}, container


def check_manifest(docs):
    by_kind = {}
    for doc in docs:
        name = doc["metadata"]["name"]
        check_fields(doc, f"V1{doc['kind']}", f"{doc['kind']}/{name}")
        by_kind.setdefault(doc["kind"], []).append(doc)
    (pvc,) = by_kind["PersistentVolumeClaim"]
    jobs = {j["metadata"]["name"]: j for j in by_kind["Job"]}
    check(sorted(jobs) == ["datagrace-fit", "datagrace-labels", "datagrace-merge", "datagrace-mesh"],
          f"the Jobs are fit, mesh, labels and merge: {sorted(jobs)}")
    phases = [jobs[f"datagrace-{phase}"] for phase in PHASES]
    merge = jobs["datagrace-merge"]
    check("ReadWriteMany" in pvc["spec"]["accessModes"], "the shared volume is ReadWriteMany")
    merge_env, _ = container_env(merge)
    counts = set()
    for job, phase in zip(phases, PHASES):
        name, spec = job["metadata"]["name"], job["spec"]
        env, container = container_env(job)
        check(spec.get("completionMode") == "Indexed", f"{name} is an Indexed Job")
        n = spec["completions"]
        counts.add(n)
        check(int(env["DATAGRACE_SHARDS"]) == n, f"{name}: DATAGRACE_SHARDS = completions")
        check(spec["parallelism"] <= n, f"{name}: parallelism ≤ completions")
        check("$JOB_COMPLETION_INDEX" in container["args"][0], f"{name}: the shard index is JOB_COMPLETION_INDEX")
        check(f"--phase {phase}" in container["args"][0], f"{name} computes the {phase} phase")
        for key in ["VERSION", "SOURCE_DATE_EPOCH"]:
            check(env[key] == merge_env[key], f"{key} is the same in {name} and the merge")
    check(len(counts) == 1, f"the Indexed Jobs have one N: {sorted(counts)}")
    for job in (*phases, merge):
        pod = job["spec"]["template"]["spec"]
        check(pod["restartPolicy"] == "Never", f"{job['metadata']['name']} does not restart in place")
        claims = [v["persistentVolumeClaim"]["claimName"] for v in pod["volumes"]]
        check(claims == [pvc["metadata"]["name"]], f"{job['metadata']['name']} mounts the shared volume")
    return phases, merge


def run_all(commands):
    """Starts every (args, env) at once, as an array job does; all must exit 0."""
    procs = [subprocess.Popen(a, env=e, stdout=subprocess.PIPE, stderr=subprocess.PIPE) for a, e in commands]
    for p in procs:
        out, err = p.communicate()
        check(p.returncode == 0, f"{' '.join(map(str, p.args))[:90]}… exits 0 {err.decode()[-300:]}")


def released_sums(out):
    path = Path(out) / "datagrace-1.0.0/SHA256SUMS"
    return path.read_text() if path.exists() else ""


def run_kubernetes(binary, phases, merge, tmp):
    data = Path(tmp) / "k8s"
    shutil.copytree(Path(tmp) / "raw", data / "raw")
    base = dict(os.environ, PATH=f"{Path(binary).parent}:{os.environ['PATH']}")

    def command(job, extra):
        env, container = container_env(job)
        script = container["args"][0].replace("/data", str(data))
        return container["command"] + [script], {**base, **env, **extra}

    def pods(job):
        return [command(job, {"JOB_COMPLETION_INDEX": str(k), "DATAGRACE_SHARDS": str(SHARDS)})
                for k in range(SHARDS)]

    for job in phases:
        run_all(pods(job))
    run_all([command(merge, {})])
    check(released_sums(data / "releases") == GOLDEN, "the Kubernetes release equals the golden release")
    # The recovery docs/scaling.md gives: one shard of each phase lost, each Job applied
    # again — whole shards are kept, the lost ones are computed, and the merge gives the
    # same release.
    shutil.rmtree(data / "shards" / f"shard-1-of-{SHARDS}")
    shutil.rmtree(data / "shards" / f"mesh-1-of-{SHARDS}")
    shutil.rmtree(data / "shards" / f"labels-1-of-{SHARDS}")
    kept = (data / "shards" / f"mesh-0-of-{SHARDS}" / "mesh.json").stat().st_mtime_ns
    shutil.rmtree(data / "releases")
    for job in phases:
        run_all(pods(job))
    check((data / "shards" / f"mesh-0-of-{SHARDS}" / "mesh.json").stat().st_mtime_ns == kept,
          "re-applying the Indexed Jobs keeps whole shards")
    run_all([command(merge, {})])
    check(released_sums(data / "releases") == GOLDEN, "the recovered Kubernetes release equals the golden release")


def run_kubernetes_in_image(image, phases, merge, tmp):
    data = Path(tmp) / "image"
    shutil.copytree(Path(tmp) / "raw", data / "raw")
    for d in ("shards", "releases"):
        (data / d).mkdir()
        os.chown(data / d, 10001, 10001)
    podman = os.environ.get("PODMAN", "podman").split()

    def command(job, extra):
        env, container = container_env(job)
        settings = [f"--env={k}={v}" for k, v in {**env, **extra}.items()]
        return podman + ["run", "--rm", "--network=none", f"--volume={data}:/data",
                         f"--entrypoint={container['command'][0]}", *settings, image,
                         *container["command"][1:], container["args"][0]], dict(os.environ)

    for job in phases:
        run_all([command(job, {"JOB_COMPLETION_INDEX": str(k), "DATAGRACE_SHARDS": str(SHARDS)})
                 for k in range(SHARDS)])
    run_all([command(merge, {})])
    check(released_sums(data / "releases") == GOLDEN,
          f"the Kubernetes Jobs in image {image} give the golden release")


def run_slurm(binary, tmp):
    script = ROOT / "deploy/slurm/release.sbatch"
    check(subprocess.run(["bash", "-n", script]).returncode == 0, "release.sbatch is valid bash")
    directives = [l for l in script.read_text().splitlines() if l.startswith("#SBATCH")]
    check(all(re.fullmatch(r"#SBATCH --[a-z-]+=\S+", l) for l in directives), "every #SBATCH line is --option=value")
    env = dict(
        os.environ,
        DATAGRACE=str(Path(binary).resolve()),
        RAW=str(Path(tmp) / "raw"),
        SHARDS=str(Path(tmp) / "slurm/shards"),
        OUT=str(Path(tmp) / "slurm/releases"),
        VERSION="1.0.0",
        SOURCE_DATE_EPOCH="1797120000",
        SLURM_CPUS_PER_TASK="1",
    )
    for phase in PHASES:
        tasks = [dict(env, SLURM_ARRAY_TASK_ID=str(k), SLURM_ARRAY_TASK_COUNT=str(SHARDS), DATAGRACE_PHASE=phase)
                 for k in range(SHARDS)]
        run_all([(["bash", script], e) for e in tasks])
    run_all([(["bash", script], env)])
    check(released_sums(Path(tmp) / "slurm/releases") == GOLDEN, "the Slurm release equals the golden release")


def main():
    binary = sys.argv[1]
    docs = list(yaml.safe_load_all((ROOT / "deploy/k8s/release-job.yaml").read_text()))
    phases, merge = check_manifest(docs)
    with tempfile.TemporaryDirectory() as tmp:
        synth = [binary, "synth", f"{tmp}/raw", "--participants", "3", "--seconds", "3", "--seed", "0"]
        subprocess.run(synth, check=True, stdout=subprocess.DEVNULL)
        run_kubernetes(binary, phases, merge, tmp)
        if "--image" in sys.argv:
            run_kubernetes_in_image(sys.argv[sys.argv.index("--image") + 1], phases, merge, tmp)
        run_slurm(binary, tmp)
    print(f"{len(failures)} failure(s)")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
