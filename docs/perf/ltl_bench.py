"""LTL performance figures (a benchmark, not a test): evaluate on 100k ticks, monitor tick cost.

Run from the repository root:

    .venv/bin/python docs/perf/ltl_bench.py [--ticks 100000] [--regions 32] [--seed 0]

Formulas: the industrial survey shape ``F(AND_r (visible(x,r) | visible(y,r)))`` over 32
regions (64 atoms) and the wildlife formula ``G !visible(x,R) & F visible(x,G)``. Traces are
seeded random three-valued observations that keep both formulas undecided to the end (the
survey never covers every region at once; R stays occluded, G never fully visible), so every
tick does real work. Two observation regimes for the monitor: "steady" (the relevant atoms
rarely change, as in flight: a value flips with probability 1 % per tick) and "noisy" (one
random atom is redrawn every tick, mostly new (state, observation) pairs).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from planner.ltl import Monitor, evaluate, parse


def survey(n: int) -> str:
    return "F (" + " & ".join(f"(visible(x,r{i}) | visible(y,r{i}))" for i in range(n)) + ")"


WILDLIFE = "G !visible(x,R) & F visible(x,G)"


def make_trace(
    keys: list[str],
    ticks: int,
    rng: np.random.Generator,
    *,
    p_flip: float,
    hold: dict[str, bool | None],
) -> list[dict[str, bool | None]]:
    """Random walk over three-valued atom values; ``hold`` pins some atoms (undecided runs)."""
    values = [True, False, None]
    cur = {k: values[int(rng.integers(3))] for k in keys}
    cur.update(hold)
    out = []
    flips = rng.random((ticks, len(keys))) < p_flip
    draws = rng.integers(0, 3, size=(ticks, len(keys)))
    for t in range(ticks):
        for j in np.flatnonzero(flips[t]):
            k = keys[j]
            if k not in hold:
                cur[k] = values[int(draws[t, j])]
        out.append(dict(cur))
    return out


def time_evaluate(text: str, trace, repeat: int = 3) -> tuple[float, float]:
    """Best of ``repeat``: (wall s, CPU s of this process)."""
    f = parse(text)
    best, best_cpu = float("inf"), float("inf")
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        evaluate(f, trace)
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return best, best_cpu


def time_monitor(text: str, trace) -> dict[str, float]:
    """Per-tick wall times (timed loop) and the CPU time of an untimed loop."""
    f = parse(text)
    t0 = time.perf_counter()
    m = Monitor(f)
    build = time.perf_counter() - t0
    per = []
    for obs in trace:
        t0 = time.perf_counter()
        m.step(obs)
        per.append(time.perf_counter() - t0)
    assert m.verdict.value == "INCONCLUSIVE", m.verdict
    m2 = Monitor(f)
    c0 = time.process_time()
    for obs in trace:
        m2.step(obs)
    cpu = time.process_time() - c0
    tenth = len(per) // 10
    return {
        "build_ms": build * 1e3,
        "first_tick_ms": per[0] * 1e3,
        "cpu_us": cpu / len(trace) * 1e6,
        "median_us": statistics.median(per[1:]) * 1e6,
        "p99_us": float(np.percentile(per[1:], 99)) * 1e6,
        "first10_us": statistics.median(per[1:tenth]) * 1e6,
        "last10_us": statistics.median(per[-tenth:]) * 1e6,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=100_000)
    ap.add_argument("--regions", type=int, default=32)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    n = args.regions
    survey_keys = [f"visible({r},r{i})" for r in "xy" for i in range(n)]
    # region r0 is never fully seen by anyone: the survey stays open
    survey_hold = {"visible(x,r0)": None, "visible(y,r0)": False}
    wild_keys = ["visible(x,R)", "visible(x,G)"]
    wild_hold = {"visible(x,R)": False}
    cases = [
        (f"survey, {n} regions ({2 * n} atoms)", survey(n), survey_keys, survey_hold),
        (f"wildlife, {WILDLIFE}", WILDLIFE, wild_keys, wild_hold),
    ]
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, ticks={args.ticks}")
    for name, text, keys, hold in cases:
        steady = make_trace(keys, args.ticks, rng, p_flip=0.01, hold=hold)
        if name.startswith("wildlife"):
            for obs in steady:
                obs["visible(x,G)"] = obs["visible(x,G)"] and None  # never True
        wall, cpu = time_evaluate(text, steady)
        print(f"\n{name}")
        print(
            f"  evaluate, {args.ticks} ticks: CPU {cpu * 1e3:.0f} ms "
            f"({cpu / args.ticks * 1e6:.2f} us/tick), wall {wall * 1e3:.0f} ms"
        )
        noisy = _noisy(keys, hold, args.ticks, rng, name)
        wall, cpu = time_evaluate(text, noisy)
        print(
            f"  evaluate, {args.ticks} noisy ticks: CPU {cpu * 1e3:.0f} ms "
            f"({cpu / args.ticks * 1e6:.2f} us/tick), wall {wall * 1e3:.0f} ms"
        )
        for regime, trace in (("steady", steady), ("noisy", noisy)):
            r = time_monitor(text, trace)
            print(
                f"  monitor, {regime}: CPU {r['cpu_us']:.1f} us/tick; wall median "
                f"{r['median_us']:.1f} us, p99 {r['p99_us']:.1f} us, median of first/last 10% "
                f"{r['first10_us']:.1f}/{r['last10_us']:.1f} us; build {r['build_ms']:.1f} ms, "
                f"first tick {r['first_tick_ms']:.2f} ms"
            )


def _noisy(keys, hold, ticks, rng, name):
    values = [True, False, None]
    cur = dict.fromkeys(keys, False)
    cur.update(hold)
    free = [k for k in keys if k not in hold]
    out = []
    for _ in range(ticks):
        k = free[int(rng.integers(len(free)))]
        v = values[int(rng.integers(3))]
        if name.startswith("wildlife") and v is True:
            v = None
        cur[k] = v
        out.append(dict(cur))
    return out


if __name__ == "__main__":
    main()
