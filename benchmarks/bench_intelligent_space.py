"""The Intelligent Space scenario's numbers: clearance, degraded sensing, and the cost per step.

    python benchmarks/bench_intelligent_space.py [--stop-time T] [--repeat R] [--json]

Runs, in one process from the core math (no FMUs):

* the scenario of ``wmr_cosim.core.intelligent_space`` on-line and off-line, on-line with other
  person models (circle radius, the paper's source strength), and with a random link with and
  without the odometry fallback: final distance to the goal, min clearance (to what, when), the
  share of steps without a camera estimate, the largest estimate error, divergence;
* ``sensing_degradation`` over a wider grid than the tests: rms and largest tracking error,
  largest estimate error, divergence time, for camera latency, noise and link losses with and
  without the odometry fallback, to ``--stop-time`` (default 600 s);
* the cost of one macro step (median of R runs of 1200 s) of the paper case's in-process loop
  and of the scenario's, on-line and off-line.

The machine's load changes the times; compare numbers from one invocation.
"""

import argparse
import json
import statistics
import time
from dataclasses import replace


def scenario_rows():
    from wmr_cosim.core.intelligent_space import (ONLINE, POSITIONING, estimate_errors, intelligent_space_setup,
                                                  simulate_intelligent_space)
    from wmr_cosim.core.online_planner import PERSON_SOURCE, OnlineParameters
    from wmr_cosim.core.positioning import SOURCE_CAMERA

    cases = [("on-line, circle a = 1 m (the scenario)", 1, ONLINE, POSITIONING),
             ("off-line (the paper's planner)", 0, ONLINE, POSITIONING)]
    cases += [(f"on-line, circle a = {a} m", 1, replace(ONLINE, person_radius=a), POSITIONING) for a in (0.7, 1.5)]
    cases += [("on-line, no prediction", 1, replace(ONLINE, prediction_points=0), POSITIONING)]
    cases += [(f"on-line, source (9) q = {q}", 1, OnlineParameters(person_model=PERSON_SOURCE, person_q=q), POSITIONING)
              for q in (0.02, 0.05, 0.1)]
    for up, down in ((60.0, 5.0), (30.0, 10.0)):
        for fallback, how in ((1, "odometry"), (0, "hold")):
            lossy = replace(POSITIONING, loss_mean_up_time=up, loss_mean_down_time=down, odometry_fallback=fallback)
            cases.append((f"on-line, random link T_up = {up:g} s, T_down = {down:g} s, {how}", 1, ONLINE, lossy))
    rows = []
    for label, mode, online, positioning in cases:
        run = simulate_intelligent_space(intelligent_space_setup(mode, online=online, positioning=positioning),
                                         stop_on_divergence=True)
        c = run.clearance
        source = run.signals["is_positioning.source"]
        rows.append(dict(case=label, final_distance=run.final_distance, min_clearance=c.distance, what=c.what,
                         when=c.time, not_camera=sum(1 for v in source if v != SOURCE_CAMERA) / len(source),
                         max_estimate_error=max(estimate_errors(run)),
                         diverged_at=run.diverged[0] if run.diverged else None))
    return rows


def degradation_rows(stop_time):
    from wmr_cosim.core.intelligent_space import sensing_degradation

    result = sensing_degradation(latencies=(0, 20, 40, 60, 70, 80), sigmas=(0.0, 0.01, 0.02, 0.04, 0.05, 0.06, 0.1),
                                 loss_durations=(5.0, 8.0, 10.0, 30.0, 100.0, 300.0), stop_time=stop_time)
    rows = []
    for group, points in result.items():
        for value, p in points.items():
            rows.append(dict(varied=group, value=value, **p._asdict()))
    return rows


def step_costs(repeat):
    from wmr_cosim.core.closed_loop import paper_case_setup, simulate_closed_loop
    from wmr_cosim.core.intelligent_space import intelligent_space_setup, simulate_intelligent_space

    runs = {
        "paper case (closed_loop)": lambda: simulate_closed_loop(paper_case_setup(), 1200.0, 0.1),
        "scenario on-line": lambda: simulate_intelligent_space(intelligent_space_setup(1)),
        "scenario off-line": lambda: simulate_intelligent_space(intelligent_space_setup(0)),
    }
    costs = {}
    for name, run in runs.items():
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            run()
            times.append(time.perf_counter() - t0)
        costs[name] = statistics.median(times) / 12000 * 1e6
    return costs


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=600.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    out = dict(scenario=scenario_rows(), degradation=degradation_rows(args.stop_time),
               step_us=step_costs(args.repeat))
    if args.json:
        print(json.dumps(out, indent=1))
        return
    for title, rows in (("scenario", out["scenario"]), ("degradation", out["degradation"])):
        print(f"## {title}")
        keys = list(rows[0])
        print("| " + " | ".join(keys) + " |")
        print("|" + "---|" * len(keys))
        for row in rows:
            print("| " + " | ".join(_fmt(row[k]) for k in keys) + " |")
        print()
    print("## cost per macro step (us, median)")
    for name, us in out["step_us"].items():
        print(f"- {name}: {us:.1f}")


if __name__ == "__main__":
    main()
