"""Test process: a stand-in fleet robot. It asks /fleet/claim_aisle for work, "drives" each granted route and
aisle line at --speed (m/s of its own clock, which starts at 0), reports AisleProgress at 5 Hz, reports the
lease finished when it reaches the line's end and asks again. Exit 0 on FINISHED, 3 on REFUSED.
--stuck: after its first grant it keeps reporting (its clock runs) without ever moving, and asks again once
its lease shows revoked."""

from __future__ import annotations

import argparse
import math
import sys
import time

import rclpy
from picker_common import qos
from picker_interfaces.msg import AisleLeases, AisleProgress
from picker_interfaces.srv import ClaimAisle
from rclpy.time import Time


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robot", required=True)
    ap.add_argument("--x", type=float, required=True)
    ap.add_argument("--y", type=float, required=True)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--stuck", action="store_true")
    ap.add_argument("--fleet", default="/fleet")
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node(f"standin_{a.robot}")
    client = node.create_client(ClaimAisle, f"{a.fleet}/claim_aisle")
    pub = node.create_publisher(AisleProgress, f"{a.fleet}/progress", qos.STATE)
    revoked: set[str] = set()
    node.create_subscription(AisleLeases, f"{a.fleet}/leases",
                             lambda m: revoked.update(le.lease for le in m.leases if le.state == "revoked"),
                             qos.LATCHED)
    t0 = time.monotonic()
    x, y = a.x, a.y
    finished = ""

    def clock() -> float:
        return time.monotonic() - t0

    def report(lease: str, work_s: float) -> None:
        msg = AisleProgress(robot=a.robot, lease=lease, aisle=-1, phase="drive", work_s=work_s, picked=0,
                            attempts=0, x=x, y=y)
        msg.header.stamp = Time(nanoseconds=int(clock() * 1e9)).to_msg()
        pub.publish(msg)

    def claim() -> ClaimAisle.Response:
        while not client.service_is_ready():
            rclpy.spin_once(node, timeout_sec=0.1)
        req = ClaimAisle.Request(robot=a.robot, finished_lease=finished, x=x, y=y)
        req.stamp = Time(nanoseconds=int(clock() * 1e9)).to_msg()
        fut = client.call_async(req)
        while not fut.done():
            rclpy.spin_once(node, timeout_sec=0.05)
        return fut.result()

    try:
        while True:
            res = claim()
            print(f"{a.robot}: status {res.status} lease {res.lease!r}: {res.message}", flush=True)
            if res.status == ClaimAisle.Response.FINISHED:
                return 0
            if res.status == ClaimAisle.Response.REFUSED:
                return 3
            if res.status == ClaimAisle.Response.WAIT:
                finished = ""
                t_wait = clock()
                while clock() - t_wait < 0.5:
                    report("", math.nan)
                    rclpy.spin_once(node, timeout_sec=0.1)
                continue
            finished = ""
            pts = [(p.x, p.y) for p in res.route] + [(res.start.x, res.start.y)]
            line = math.dist((res.start.x, res.start.y), (res.end.x, res.end.y))
            legs = [(pts[k], pts[k + 1]) for k in range(len(pts) - 1)] + [((res.start.x, res.start.y),
                                                                              (res.end.x, res.end.y))]
            if a.stuck:
                while res.lease not in revoked:
                    report(res.lease, 0.5)
                    rclpy.spin_once(node, timeout_sec=0.2)
                continue
            for k, (p, q) in enumerate(legs):
                length, t_leg = math.dist(p, q), clock()
                on_work = k == len(legs) - 1
                while True:
                    s = min(length, (clock() - t_leg) * a.speed)
                    u = s / length if length > 0 else 1.0
                    x, y = p[0] + u * (q[0] - p[0]), p[1] + u * (q[1] - p[1])
                    report(res.lease, s if on_work else math.nan)
                    rclpy.spin_once(node, timeout_sec=0.2)
                    if s >= length:
                        break
            print(f"{a.robot}: drove {res.lease} ({line:.2f} m of aisle)", flush=True)
            finished = res.lease
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
