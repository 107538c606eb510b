"""Node-callback fuzz campaign (issue 12, the ROS part): hostile messages for every
subscription of the controller, the planner and the simulators (test/ros/hostile.py),
delivered to the real callbacks of active in-process nodes.

Counts per subscription and in total: messages, bad messages (oracle), messages answered
(a command / plan / next sample), bad messages answered safely (zero torque), messages
with a diagnostic, node deaths (a callback raised: must be 0) and messages with a
non-finite output (must be 0).  Exit status 1 if any property was violated.

Run:  ``./dev python -m benchmarks.fuzz_nodes --messages 10000 [--seed 1] [--json out.json]``
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import platform
import sys
import time
from pathlib import Path

import rclpy  # noqa: E402
from hypothesis import HealthCheck, Phase, given, seed, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from test.ros.hostile import TARGETS, Capture, Harness, fleet  # noqa: E402

COLUMNS = ("messages", "bad", "answers", "safe_answers", "diagnostics", "deaths", "non_finite")


def run_node(harness, node, targets, n: int, rng_seed: int):
    """``n`` hostile messages for ``node``, each on one of its ``targets`` (hypothesis,
    generation only: no shrinking)."""
    @seed(rng_seed)
    @settings(max_examples=n, deadline=None, database=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(st.data())
    def run(data):
        target = data.draw(st.sampled_from(targets))
        harness.check(node, target, data.draw(target.messages(node)))
    run()


def campaign(messages: int, rng_seed: int = 1) -> Harness:
    """About ``messages`` messages, spread over the nodes by their number of targets."""
    context = rclpy.Context()
    rclpy.init(context=context)
    capture = Capture()
    try:
        with capture.installed(), fleet(context) as nodes:
            harness = Harness(capture, strict=False)
            for i, (name, node) in enumerate(nodes.items()):
                targets = [t for t in TARGETS if t.node == name]
                n = -(-messages * len(targets) // len(TARGETS))
                run_node(harness, node, targets, n, rng_seed + i)
                capture.outputs.clear()
    finally:
        rclpy.try_shutdown(context=context)
    return harness


def table(stats) -> str:
    rows = ["| subscription | " + " | ".join(COLUMNS) + " |",
            "|---|" + "---:|" * len(COLUMNS)]
    for key in sorted(stats.messages):
        rows.append(f"| {key} | " + " | ".join(
            f"{getattr(stats, c)[key]:,}" for c in COLUMNS) + " |")
    rows.append("| **total** | " + " | ".join(
        f"**{sum(getattr(stats, c).values()):,}**" for c in COLUMNS) + " |")
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--messages", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", help="write the counts here")
    a = ap.parse_args(argv)
    t0 = time.monotonic()
    harness = campaign(a.messages, a.seed)
    wall = time.monotonic() - t0
    stats = harness.stats
    print(table(stats))
    print(f"{sum(stats.messages.values())} messages in {wall:.1f} s on {platform.node()} "
          f"({os.cpu_count()} cpus, load {os.getloadavg()[0]:.1f})")
    kinds = collections.Counter((key, problem[:120]) for key, problem, _ in stats.violations)
    for (key, problem), n in kinds.most_common():
        example = next(m for k, p, m in stats.violations if (k, p[:120]) == (key, problem))
        print(f"VIOLATION x{n} {key}: {problem}\n    e.g. {example!r:.300}")
    if a.json:
        Path(a.json).write_text(json.dumps({c: dict(getattr(stats, c)) for c in COLUMNS}))
    return 0 if not stats.violations else 1


if __name__ == "__main__":
    sys.exit(main())
