"""Controller answer latency under a bad-input flood (not a test; figures go to RESULTS.md).

    ./dev python -m benchmarks.bench_flood [--samples 5000] [--rate 1000]

The ``stance_controller`` executable runs as its own process; this process is the driver:
it publishes ``hopper/joint_states`` at ``--rate`` Hz (steady timer), in ``flood`` mode every
other one with a NaN velocity (out of range: rejected, answered with the safe command), and
measures for every sample the wall time from its publish to the arrival of the
``hopper/leg_command`` carrying its stamp.  Reported: p50 / p99 / max latency and the
samples without an answer, for ``clean`` and ``flood``, with the load average.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import time
from pathlib import Path

import test.ros.ros_env  # noqa: E402,F401  (ROS env: loopback discovery, private domain, log dir)
from mdslip_core.state import PolarState  # noqa: E402
from mdslip_core.units import RobotParams  # noqa: E402
from mdslip_ros import conversions as cv  # noqa: E402
from mdslip_ros import topics  # noqa: E402
from test.ros.domains import private_domain  # noqa: E402
from test.ros.ros_procs import Proc, executable, ros_context, spin_until  # noqa: E402

WARM_UP = 200  #: samples sent before the measured ones


def run(mode: str, samples: int, rate: float, tmp: Path) -> dict:
    from rclpy.clock import Clock, ClockType
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    p = RobotParams()
    writer = cv.JointStateWriter(topics.STATE_JOINTS, topics.BODY_FRAME)
    x = PolarState(1.0, 0.2, -0.5, -1.1)
    good = cv.leg_state_values(x, 0.0, 0.0, p)
    bad = (good[0], (math.nan, good[1][1]), good[2])
    with ros_context() as (ctx, _):
        proc = Proc([executable("stance_controller")], tmp / f"controller_{mode}.log")
        node = Node("flood_driver", context=ctx)
        sent, got = {}, {}
        pub = node.create_publisher(topics.TYPES[topics.LEG_STATE], topics.LEG_STATE,
                                    topics.qos(topics.LEG_STATE))
        sub = node.create_subscription(topics.TYPES[topics.LEG_COMMAND], topics.LEG_COMMAND,
                                 lambda raw: got.setdefault(cv.stamp_of_raw(raw),
                                                            time.monotonic()),
                                 topics.qos(topics.LEG_COMMAND), raw=True)
        ex = EventsExecutor(context=ctx)
        ex.add_node(node)
        try:
            assert spin_until(ex, lambda: pub.get_subscription_count() > 0
                              and sub.get_publisher_count() > 0, 120), proc.output()
            i = [0]

            def tick():
                if i[0] >= samples + WARM_UP:
                    return
                ns = (i[0] + 1) * int(1e9 / rate)
                values = bad if (mode == "flood" and i[0] % 2) else good
                data = writer.encode(ns, *values)
                sent[ns] = time.monotonic()
                pub.publish(data)
                i[0] += 1
            node.create_timer(1.0 / rate, tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
            spin_until(ex, lambda: len(got) >= samples + WARM_UP, samples / rate + 30.0)
        finally:
            ex.shutdown()
            node.destroy_node()
            proc.stop()
    warm = WARM_UP * int(1e9 / rate)  # the first samples (discovery settling) not counted
    sent = {ns: t for ns, t in sent.items() if ns > warm}
    lat = sorted((got[ns] - t) * 1e3 for ns, t in sent.items() if ns in got)
    q = (lambda f: lat[min(len(lat) - 1, int(f * len(lat)))]) if lat else (lambda f: math.nan)
    return {"mode": mode, "sent": len(sent), "answered": len(lat),
            "unanswered": len(sent) - len(lat), "p50_ms": q(0.5), "p99_ms": q(0.99),
            "max_ms": lat[-1] if lat else math.nan}


def main() -> int:
    import tempfile
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=5000)
    ap.add_argument("--rate", type=float, default=1000.0)
    a = ap.parse_args()
    print(f"{platform.node()} {platform.processor() or platform.machine()} "
          f"{os.cpu_count()} cpus, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
          f"load {os.getloadavg()[0]:.1f}")
    with private_domain(), tempfile.TemporaryDirectory() as tmp:
        for mode in ("clean", "flood"):
            r = run(mode, a.samples, a.rate, Path(tmp))
            print(f"{r['mode']:6s} sent {r['sent']} answered {r['answered']} unanswered "
                  f"{r['unanswered']}  p50 {r['p50_ms']:.2f} ms  p99 {r['p99_ms']:.2f} ms  "
                  f"max {r['max_ms']:.2f} ms  (load {os.getloadavg()[0]:.1f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
