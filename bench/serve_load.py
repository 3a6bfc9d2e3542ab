#!/usr/bin/env python3
"""Load check of `cleftplate serve` (not run by CI): N sequential designs, then M designs posted at
once, against one server; every request must succeed, and the server's memory must not grow.

    python3 bench/serve_load.py [build/release] [--sequential 50] [--concurrent 4] [--workers 2]

Prints each design's time and the server's resident memory (VmRSS) after it, then a summary.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
import uuid


def request(url, method="GET", body=None, headers=None):
    req = urllib.request.Request(url, data=body, method=method, headers=headers or {})
    with urllib.request.urlopen(req, timeout=120) as r:
        return r.status, r.read()


def post_json(url, payload):
    return request(url, "POST", json.dumps(payload).encode(), {"Content-Type": "application/json"})


def upload(url, path):
    boundary = uuid.uuid4().hex
    with open(path, "rb") as f:
        data = f.read()
    body = (f"--{boundary}\r\nContent-Disposition: form-data; name=\"scan\"; filename=\"{os.path.basename(path)}\"\r\n"
            "Content-Type: application/octet-stream\r\n\r\n").encode() + data + f"\r\n--{boundary}--\r\n".encode()
    return request(url, "POST", body, {"Content-Type": f"multipart/form-data; boundary={boundary}"})


def start_server(exe, work, workers):
    """`cleftplate serve` on a free port with its data in `work`: (process, API base URL)."""
    server = subprocess.Popen([exe, "serve", "--port", "0", "--workers", str(workers), "--data-dir", os.path.join(work, "data")],
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    return server, re.search(r"http://[0-9.]+:[0-9]+/", server.stdout.readline()).group(0) + "api/"


def new_case_with_scan(base, pseudonym, scan):
    """A case with one uploaded scan: (case id, scan id)."""
    _, body = post_json(base + "cases", {"pseudonym": pseudonym})
    case_id = json.loads(body)["id"]
    _, body = upload(base + f"cases/{case_id}/scans", scan)
    return case_id, json.loads(body)["id"]


def design_and_wait(base, case_id, scan_id, parameters, poll=0.1):
    """Posts a design and polls until it ends: (seconds from request to end, the design's record)."""
    start = time.monotonic()
    status, body = post_json(base + f"cases/{case_id}/designs", {"scan_id": scan_id, "parameters": parameters})
    if status != 202:
        raise RuntimeError(f"POST design: {status}")
    design_id = json.loads(body)["id"]
    while True:
        d = json.loads(request(base + f"designs/{design_id}")[1])
        if d["status"] in ("done", "failed"):
            break
        time.sleep(poll)
    seconds = time.monotonic() - start
    if d["status"] != "done":
        raise RuntimeError(f"design {design_id} failed: {d.get('error')}")
    return seconds, d


def rss_mib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build", nargs="?", default="build/release")
    ap.add_argument("--sequential", type=int, default=50)
    ap.add_argument("--concurrent", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--triangles", type=int, default=50000)
    args = ap.parse_args()
    exe = os.path.join(args.build, "cleftplate")
    work = tempfile.mkdtemp(prefix="cleftplate-load-")
    scan = os.path.join(work, "scan.stl")
    subprocess.run([exe, "phantom", "--type", "uclp", "--side", "left", "--seed", "91", "--noise", "0.05", "--pose", "random",
                    "--triangles", str(args.triangles), "-o", scan], check=True, stdout=subprocess.DEVNULL)
    server, base = start_server(exe, work, args.workers)
    failures = []
    try:
        case_id, scan_id = new_case_with_scan(base, "LOAD-1", scan)

        def design(extension):
            seconds, d = design_and_wait(base, case_id, scan_id, {"buccal_extension": extension})
            status, stl = request(base + f"designs/{d['id']}/plate.stl")
            if status != 200 or len(stl) < 84:
                raise RuntimeError(f"design {d['id']}: plate.stl {status}")
            return seconds, d["result"]["printable"]

        memory = []
        times = []
        for i in range(args.sequential):
            try:
                seconds, printable = design([0.0, 0.5, 1.0][i % 3])
                times.append(seconds)
            except Exception as e:  # counted, and the run goes on
                failures.append(str(e))
                continue
            memory.append(rss_mib(server.pid))
            print(f"sequential {i + 1:2d}: {seconds:5.2f} s, printable {printable}, server RSS {memory[-1]:6.1f} MiB", flush=True)

        results = []

        def one(i):
            try:
                results.append(design(1.5 + 0.5 * i))
            except Exception as e:
                failures.append(str(e))

        start = time.monotonic()
        threads = [threading.Thread(target=one, args=(i,)) for i in range(args.concurrent)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        wall = time.monotonic() - start
        after = rss_mib(server.pid)
        print(f"concurrent: {len(results)} of {args.concurrent} done in {wall:.1f} s (each {', '.join(f'{r[0]:.1f}' for r in results)} s), "
              f"server RSS {after:.1f} MiB")
        if memory:
            # The allocator's arenas fill over the first designs; growth is judged after them.
            warm = min(10, len(memory) // 5)
            first = sum(memory[warm:warm + 5]) / len(memory[warm:warm + 5])
            last = sum(memory[-5:]) / len(memory[-5:])
            times.sort()
            print(f"summary: {len(times)} sequential designs, median {times[len(times) // 2]:.2f} s; server RSS after the first "
                  f"design {memory[0]:.1f} MiB, mean of designs {warm + 1}-{warm + 5} {first:.1f} MiB, of the last 5 {last:.1f} MiB, "
                  f"max {max(memory + [after]):.1f} MiB; failed requests {len(failures)}")
        for f in failures:
            print("failure:", f)
    finally:
        server.terminate()
        server.wait(timeout=120)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
