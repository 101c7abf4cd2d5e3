"""Labels as Ray tasks equal the local process pool's, bit for bit (status, proof, witnesses,
test counts); a lost task is retried, a batch lost for good raises and yields no label; the
local Ray started here leaves no process and no file behind.

One local Ray (2 CPUs) serves the whole module: starting one costs seconds.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from execution.cli import main
from planner.core.errors import ExecutorError
from planner.scene import load_scene
from planner.visibility import Status, label_pair
from planner.visibility import ray_pool as rp
from planner.visibility.pool import LabelPool
from planner.world import World
from tests.paths import HANG_S
from tests.planner.visibility.test_pool import _pairs
from tests.planner.visibility.worlds import B, world

RAY_MARKS = ("ray::", "raylet", "gcs_server", "/site-packages/ray/")  # Ray's processes
WALL_ONE = Path(__file__).parents[2] / "execution" / "data" / "wall_one.toml"


def _ray_descendants() -> dict[int, str]:
    """Live (non-zombie) descendants of this process that belong to Ray, pid -> command."""
    parent, info = {}, {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            argv = (d / "cmdline").read_bytes().decode(errors="replace").split("\0")
            cmd = " ".join(argv[:2])  # the program (or Ray's process title) and its script
        except OSError:
            continue
        rest = stat[stat.rindex(")") + 2 :].split()
        parent[int(d.name)] = int(rest[1])
        info[int(d.name)] = (rest[0], cmd)
    me, out = os.getpid(), {}
    for pid, (state, cmd) in info.items():
        p = pid
        while p > 1 and p != me:
            p = parent.get(p, 0)
        if p == me and state != "Z" and any(m in cmd for m in RAY_MARKS):
            out[pid] = cmd
    return out


def _alive(pids) -> list[int]:
    live = []
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            live.append(pid)
    return live


@pytest.fixture(scope="module")
def runtime():
    home_token = Path.home() / ".ray" / "auth_token"
    had_token = home_token.exists()
    rt = rp.RayRuntime(workers=2)
    assert rt.started and rt.cpus() == 2
    tmp = rt._tmp
    assert tmp is not None and os.path.isfile(os.path.join(tmp, "auth_token"))
    yield rt
    seen = _ray_descendants()
    assert seen, "the local Ray's processes should be this process's descendants"
    rt.close()
    deadline = time.monotonic() + 20
    while _alive(seen) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _alive(seen), f"left running: {[seen[p] for p in _alive(seen)]}"
    assert not os.path.exists(tmp)  # sessions, logs, sockets and token all under it
    assert home_token.exists() == had_token  # Ray's default token file was not written
    assert rp.TOKEN_ENV not in os.environ or os.environ[rp.TOKEN_ENV] != os.path.join(
        tmp, "auth_token"
    )
    # a second local Ray in the same process starts too (Ray keeps its first token)
    w = world([B([8, 20, 0], [12, 30, 14])])
    pairs = _pairs(3, 1)
    with rp.RayLabelPool(w.scene, workers=1) as pool:
        assert pool.map(pairs) == [label_pair(w, a, b) for a, b in pairs]


@pytest.fixture(scope="module")
def mixed_world():
    return world(
        [
            B([19.9, 0, 0], [20.1, 11.8, 20]),
            B([19.9, 12.2, 0], [20.1, 40, 20]),
            B([8, 20, 0], [12, 30, 14]),
            ("heights", [0, 0], [40, 40], [[0, 1, 0], [1, 3, 1], [0, 1, 0]]),
        ]
    )


@pytest.mark.parametrize(("method", "n"), [("fast", 24), ("paper", 8)])
def test_ray_labels_equal_the_local_pool(runtime, mixed_world, method, n):
    pairs = _pairs(n, 3)
    with LabelPool(mixed_world.scene, workers=2, method=method) as pool:
        local = pool.map(pairs)
    with rp.RayLabelPool(mixed_world.scene, workers=2, method=method) as pool:
        assert pool.workers == 2
        remote = pool.map(pairs)
        assert pool.map(pairs[::-1]) == remote[::-1]  # order kept, worlds reused
    assert remote == local  # every field: status, proof, both witnesses, tests
    assert [label_pair(mixed_world, a, b, method=method) for a, b in pairs] == local
    statuses = {lab.status for lab in local}
    assert len(statuses) >= 2
    if method == "fast":
        assert Status.PARTIAL in statuses and len(statuses) >= 3


def test_a_lost_task_is_retried_with_the_same_labels(runtime, mixed_world, tmp_path):
    pairs = _pairs(24, 7)
    marker = tmp_path / "crashed"
    with rp.RayLabelPool(mixed_world.scene, fault=str(marker)) as pool:
        got = pool.map(pairs)
    assert marker.exists()  # one worker process did die mid-batch
    assert got == [label_pair(mixed_world, a, b) for a, b in pairs]


def test_ray_messages_go_to_stderr(runtime, capsys):
    """Ray's raylet messages (a worker lost, a task retried) would land on stdout, where the
    plan or the labels go: the runtime sends them to stderr.
    """
    import ray._private.worker as rw

    rw.print_to_stdstream(
        {"lines": ["a worker died"], "pid": "raylet", "is_err": False}, ignore_prefix=False
    )
    out = capsys.readouterr()
    assert "a worker died" in out.err and "a worker died" not in out.out


def test_a_batch_lost_for_good_raises_and_yields_no_label(runtime, mixed_world, tmp_path):
    pairs = _pairs(24, 7)
    with (
        rp.RayLabelPool(mixed_world.scene, fault=str(tmp_path / "x"), max_retries=0) as pool,
        pytest.raises(ExecutorError, match="lost after 0 retries"),
    ):
        pool.map(pairs)
    with rp.RayLabelPool(mixed_world.scene) as pool:  # the runtime is still usable
        assert pool.map(pairs[:3]) == [label_pair(mixed_world, a, b) for a, b in pairs[:3]]


def test_plan_with_executor_ray_is_the_local_plan(runtime, tmp_path, monkeypatch, capsys):
    """The CLI end to end: ``plan --executor ray`` writes the plan ``--executor local`` writes
    (cells, waypoints and the certificate of every label it relies on), with Ray doing the work.
    """
    calls = []
    real_map = rp.RayLabelPool.map

    def counting_map(self, pairs):
        calls.append(len(pairs))
        return real_map(self, pairs)

    monkeypatch.setattr(rp.RayLabelPool, "map", counting_map)
    docs = {}
    for executor in ("local", "ray"):
        out = tmp_path / f"{executor}.json"
        argv = ["plan", str(WALL_ONE), "--workers", "2", "--executor", executor, "--out", str(out)]
        assert main(argv) == 0
        docs[executor] = json.loads(out.read_text())
        docs[executor].pop("stats")  # timings
    assert docs["ray"] == docs["local"]
    assert docs["ray"]["status"] == "found"
    assert calls and sum(calls) >= 8  # the labels did go through Ray
    capsys.readouterr()


def test_the_cli_joins_a_running_cluster(runtime, tmp_path):
    """``parkrangers label --executor ray --ray-address ADDR`` in another process joins the
    running Ray as a second driver and writes the labels computed here.
    """
    address = runtime.ray.get_runtime_context().gcs_address
    scene = load_scene(WALL_ONE)
    pairs = _wall_pairs(40, 11)
    doc = [{"a": _box(a), "b": _box(b)} for a, b in pairs]
    (tmp_path / "pairs.json").write_text(json.dumps(doc))
    env = {**os.environ, rp.TOKEN_ENV: os.path.join(runtime._tmp, "auth_token")}
    env.pop("RAY_ADDRESS", None)
    exe = Path(sys.executable).with_name("parkrangers")
    out = tmp_path / "labels.json"
    argv = [exe, "label", WALL_ONE, "--pairs", tmp_path / "pairs.json", "--executor", "ray"]
    argv += ["--ray-address", address, "--out", out]
    r = subprocess.run(
        [str(a) for a in argv], capture_output=True, text=True, env=env, timeout=HANG_S
    )
    assert r.returncode == 0, r.stderr
    w = World(scene)
    want = [{**d, **label_pair(w, a, b).to_json()} for d, (a, b) in zip(doc, pairs)]
    assert json.loads(out.read_text()) == json.loads(json.dumps(want))



def _wall_pairs(n: int, seed: int) -> list:
    """Random box pairs inside wall_one's 16 x 16 x 12 world."""
    rng = np.random.default_rng(seed)
    lo = rng.uniform([0, 0, 0], [14, 14, 10], (n, 2, 3))
    size = rng.uniform(0.3, 2.0, (n, 2, 3))
    return [(B(lo[k, 0], lo[k, 0] + size[k, 0]), B(lo[k, 1], lo[k, 1] + size[k, 1])) for k in range(n)]


def _box(b):
    return {"min": list(b.lo), "max": list(b.hi)}
