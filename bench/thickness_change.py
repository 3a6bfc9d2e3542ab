#!/usr/bin/env python3
"""The GUI's case (not run by CI): one scan designed once, then again with only the plate's
thickness changed, which reuses the landmarks and the registration of the design before.

    python3 bench/thickness_change.py [build/release] [--triangles 158000] [--changes 6]

Prints the first design's time and each change's, both as the client sees them (request to
plate ready, polled every 10 ms) and as the server measured them (report timings, total).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from serve_load import design_and_wait, new_case_with_scan, request, start_server  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build", nargs="?", default="build/release")
    ap.add_argument("--triangles", type=int, default=158000)
    ap.add_argument("--changes", type=int, default=6)
    args = ap.parse_args()
    exe = os.path.join(args.build, "cleftplate")
    work = tempfile.mkdtemp(prefix="cleftplate-thickness-")
    scan = os.path.join(work, "scan.stl")
    subprocess.run([exe, "phantom", "--type", "uclp", "--side", "left", "--cast-base", "--seed", "7", "--noise", "0.03",
                    "--triangles", str(args.triangles), "-o", scan], check=True, stdout=subprocess.DEVNULL)
    server, base = start_server(exe, work, 1)
    try:
        case_id, scan_id = new_case_with_scan(base, "BENCH-1", scan)

        def design(thickness):
            seconds, d = design_and_wait(base, case_id, scan_id, {"thickness": thickness}, poll=0.01)
            report = json.loads(request(base + f"designs/{d['id']}/report.json")[1])
            return seconds, report["timings_s"]["total"], "reused" in report

        seconds, server_s, reused = design(2.0)
        print(f"first design: {seconds:.2f} s (server {server_s:.2f} s), reused {reused}")
        changes = []
        for i in range(args.changes):
            thickness = [2.5, 2.0, 1.8, 2.2][i % 4]
            seconds, server_s, reused = design(thickness)
            changes.append(seconds)
            print(f"thickness {thickness}: {seconds:.2f} s (server {server_s:.2f} s), reused {reused}")
        print(f"thickness changes: median {statistics.median(changes):.2f} s, min {min(changes):.2f}, max {max(changes):.2f}")
    finally:
        server.terminate()
        server.wait()


if __name__ == "__main__":
    main()
