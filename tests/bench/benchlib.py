"""Shared helpers of the benchmark scripts in tests/bench: timing of one child process (wall and CPU)
and the common command line (--emt, --runs) with the checks that the binaries exist."""
import argparse
import os
import resource
import shutil
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def cpu_children():
    """CPU time (user + system) of all waited-for children so far, s."""
    u = resource.getrusage(resource.RUSAGE_CHILDREN)
    return u.ru_utime + u.ru_stime


def timed(cmd, cwd):
    """Run `cmd` in `cwd`; (wall time, CPU time of all its threads), s. Exits with its stderr if it fails.
    `os.sync()` first, outside the timing: no run waits behind the write-back of the previous run's
    files (emt syncs its result files before renaming them; see docs/performance.md)."""
    os.sync()
    c0 = cpu_children()
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(cmd)}\n{r.stderr.decode(errors='replace')[-2000:]}")
    return dt, cpu_children() - c0


def parser(doc):
    """The argument parser every script starts from: --emt (default $CARGO_TARGET_DIR or target, then
    release/emt) and --runs (default 3)."""
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--emt", default=os.path.join(target, "release", "emt"))
    ap.add_argument("--runs", type=int, default=3)
    return ap


def check_tools(emt, ngspice=True):
    """Exit with an install hint when the emt binary (or ngspice) is missing; print the machine load."""
    if ngspice and shutil.which("ngspice") is None:
        sys.exit("ngspice is needed: apt-get install ngspice")
    if not os.path.exists(emt):
        sys.exit(f"no emt binary at {emt}: cargo build --release -p emt-cli")


def banner(runs):
    """The first line of every table: the load average and how many runs the medians are of."""
    print(f"load average before: {os.getloadavg()[0]:.2f} (on {os.cpu_count()} cores); medians of {runs} runs")
