#!/usr/bin/env python3
"""Runs a command and writes "WALL_SECONDS PEAK_RSS_KB" to a file: python3 bench/timed.py OUT CMD [ARGS...].

The command's stdout and stderr pass through; its exit status is returned. Wall time by perf_counter (three
decimals), peak memory the child's maximum resident set (getrusage)."""
import resource
import subprocess
import sys
import time

out, cmd = sys.argv[1], sys.argv[2:]
t0 = time.perf_counter()
rc = subprocess.run(cmd).returncode
seconds = time.perf_counter() - t0
peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
with open(out, "w") as f:
    f.write(f"{seconds:.3f} {peak_kb}\n")
sys.exit(rc)
