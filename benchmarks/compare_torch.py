#!/usr/bin/python3
"""Side-by-side timing of mssplace against PyTorch on the same workloads.

Run with /usr/bin/python3 (it sees Debian's torch 1.13):
    /usr/bin/python3 benchmarks/compare_torch.py --build build --threads 2 [--filter conv] [--json out.json]

Rows come from modules benchmarks/compare/<area>.py, discovered at start-up. A
module defines

    def rows(threads):
        return [{"name": "conv2d fwd+bwd 64x64x80 b8",        # what is measured
                 "bench": "bench_ops",                        # binary in <build>/benchmarks/
                 "filter": "^BM_Conv2dFwdBwd/64/64/80$",      # exact Google Benchmark name
                                                              # (a trailing /real_time may be left out)
                 "torch": callable,                           # one iteration of the same work
                 "setup": callable},                          # optional, run once before timing
                ...]

The mssplace side runs the benchmark binary with --benchmark_format=json and the
filter, after one untimed warm-up iteration (--benchmark_min_warmup_time), and takes
real_time per iteration in ms. The torch side warms up once,
then times enough calls to last --min-time seconds per sample. Both run with the
same thread count (OMP_NUM_THREADS / OPENBLAS_NUM_THREADS for the binary and
this process, and torch.set_num_threads). Repetitions are interleaved (every
row once per repetition, mssplace then torch) and the table shows medians:
name, mssplace_ms, torch_ms, ratio = mssplace / torch (< 1: mssplace faster).
--build-default DIR times a second build configured without -march beside --build
(a user's plain Release build against ours), and --isa-paths avx2,generic times
forced instruction-set paths (MSSPLACE_ISA) of that build; both add columns with
their ratio to --build. --cpu-time (with --threads 1) compares CPU time instead: on a machine shared
with other jobs wall time mostly measures the scheduler.

By default torch runs with the TUNED glibc allocator of pytorch-baseline.md
(MALLOC_MMAP_THRESHOLD_/MALLOC_TRIM_THRESHOLD_ raised, set by re-executing this
script), the fair comparison for mssplace's caching allocator; --default-malloc
turns that off.

Both sides run the same OpenBLAS kernels: OPENBLAS_CORETYPE if set, else SkylakeX
where the mssplace binaries would switch to it (ops/blas_kernels.hpp: an AVX-512
CPU that Debian's OpenBLAS 0.3.21 maps to its Haswell/Zen AVX2 kernels), else
OpenBLAS's own choice. PyTorch's convolutions (oneDNN) pick AVX-512 themselves.
"""
import argparse
import ctypes
import ctypes.util
import importlib.util
import json
import os
import re
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
TUNED = {"MALLOC_MMAP_THRESHOLD_": "1000000000000", "MALLOC_TRIM_THRESHOLD_": "1000000000000"}


def blas_coretype(env):
    """The OPENBLAS_CORETYPE both sides get (None: OpenBLAS's own choice)."""
    if "OPENBLAS_CORETYPE" in env:
        return env["OPENBLAS_CORETYPE"]
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((l.split(":", 1)[1].split() for l in f if l.startswith("flags")), [])
        if not {"avx512f", "avx512bw", "avx512dq", "avx512vl"} <= set(flags):
            return None
        lib = ctypes.CDLL(ctypes.util.find_library("openblas") or "libopenblas.so.0")
        lib.openblas_get_corename.restype = ctypes.c_char_p
        core = lib.openblas_get_corename().decode()
    except (OSError, AttributeError):
        return None
    return "SkylakeX" if core in ("Haswell", "Zen") else None


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default="build", help="build folder holding benchmarks/ (default: build)")
    ap.add_argument("--threads", type=int, default=2, help="threads for both sides (default 2)")
    ap.add_argument("--filter", default="", help="regex on row names")
    ap.add_argument("--json", default="", help="write the results to this file")
    ap.add_argument("--reps", type=int, default=5, help="interleaved repetitions (default 5)")
    ap.add_argument("--min-time", type=float, default=0.3, help="seconds per sample on each side (default 0.3)")
    ap.add_argument("--cpu-time", action="store_true",
                    help="compare CPU time instead of wall time (robust on a busy machine; needs --threads 1)")
    ap.add_argument("--default-malloc", action="store_true", help="do not tune glibc malloc for torch")
    ap.add_argument("--list", action="store_true", help="list the rows and exit")
    ap.add_argument("--build-default", default="",
                    help="a second build folder configured without -march (-DMSSPLACE_NATIVE=OFF, a user's plain "
                         "Release build): its time per row is added beside --build's, as default_ms and "
                         "default/native")
    ap.add_argument("--isa-paths", default="",
                    help="comma list of instruction-set paths (avx512, avx2, generic) also timed per row with "
                         "MSSPLACE_ISA set, on --build-default when given (else on --build); the avx2 and generic "
                         "runs also get OPENBLAS_CORETYPE=Haswell, as an AVX2 machine would. Columns <path>_ms "
                         "and <path>/native")
    return ap.parse_args()


def discover(threads):
    rows = []
    folder = os.path.join(HERE, "compare")
    for fn in sorted(os.listdir(folder)) if os.path.isdir(folder) else []:
        if not fn.endswith(".py") or fn.startswith("_"):
            continue
        spec = importlib.util.spec_from_file_location(f"compare_{fn[:-3]}", os.path.join(folder, fn))
        mod = importlib.util.module_from_spec(spec)
        try:
            spec.loader.exec_module(mod)
            for r in mod.rows(threads):
                r.setdefault("module", fn)
                rows.append(r)
        except Exception as e:  # one broken module must not hide the others
            print(f"compare_torch: skipping {fn}: {type(e).__name__}: {e}", file=sys.stderr)
    return rows


_UNIT_MS = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}


def run_mssplace(build, row, min_time, env, cpu=False):
    exe = os.path.join(build, "benchmarks", row["bench"])
    if not os.path.exists(exe):
        return None, f"missing {exe}"
    flt = row["filter"]
    if flt.endswith("$") and "real_time" not in flt:  # UseRealTime() appends /real_time to the name
        flt = flt[:-1] + "(/real_time)?$"
    # One untimed warm-up iteration first, as the torch side gets (first-touch pages, the
    # caching allocator's first fill, OpenBLAS buffers): a slow row runs a single timed
    # iteration, which would otherwise be the process's cold first one.
    cmd = [exe, f"--benchmark_filter={flt}", "--benchmark_format=json",
           f"--benchmark_min_time={min_time}", "--benchmark_min_warmup_time=1e-6"]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        return None, f"{row['bench']} exit {p.returncode}: {p.stderr.strip()[-200:]}"
    try:
        bms = [b for b in json.loads(p.stdout)["benchmarks"] if b.get("run_type", "iteration") == "iteration"]
    except (ValueError, KeyError) as e:
        return None, f"bad json from {row['bench']}: {e}"
    if not bms:
        return None, f"no benchmark matches {row['filter']}"
    b = bms[0]
    return b["cpu_time" if cpu else "real_time"] * _UNIT_MS[b.get("time_unit", "ns")], None


def time_torch(fn, min_time, cpu=False):
    clock = time.process_time if cpu else time.perf_counter
    n, t = 1, 0.0
    while True:
        t0 = clock()
        for _ in range(n):
            fn()
        t = clock() - t0
        if t >= min_time or n >= 1 << 20:
            return 1e3 * t / n
        n = max(n * 2, int(n * min_time / max(t, 1e-9) * 1.1))


def main():
    a = parse_args()
    env = dict(os.environ)
    want = {"OMP_NUM_THREADS": str(a.threads), "OPENBLAS_NUM_THREADS": str(a.threads)}
    if not a.default_malloc:
        want.update(TUNED)
    core = blas_coretype(env)
    if core:
        want["OPENBLAS_CORETYPE"] = core
    if any(env.get(k) != v for k, v in want.items()):  # glibc and libgomp read these at start-up
        env.update(want)
        os.execve(sys.executable, [sys.executable] + sys.argv, env)
    bench_env = {k: v for k, v in env.items() if k not in TUNED}  # mssplace has its own caching allocator

    if a.cpu_time and a.threads != 1:
        print("compare_torch: --cpu-time needs --threads 1 (the benchmark's cpu_time is one thread's)", file=sys.stderr)
        return 2
    import torch
    torch.set_num_threads(a.threads)
    rows = [r for r in discover(a.threads) if re.search(a.filter, r["name"])]
    if a.list:
        for r in rows:
            print(f"{r['name']:45s} {r['bench']} {r['filter']}")
        return 0
    if not rows:
        print("compare_torch: no rows (check --filter and benchmarks/compare/)", file=sys.stderr)
        return 1
    print(f"# threads {a.threads}, {a.reps} interleaved reps, torch {torch.__version__}, "
          f"torch malloc {'default' if a.default_malloc else 'TUNED'}, build {a.build}, "
          f"{'CPU' if a.cpu_time else 'wall'} time, OpenBLAS kernels {core or 'default'}", file=sys.stderr)
    for r in rows:
        if r.get("setup"):
            r["setup"]()
        r["torch"]()  # warm-up (oneDNN primitive creation, first-touch pages)
    # the mssplace variants timed per row: (column, build folder, environment)
    variants = [("mssplace", a.build, bench_env)]
    if a.build_default:
        variants.append(("default", a.build_default, bench_env))
    for isa in [p for p in a.isa_paths.split(",") if p]:
        if isa not in ("avx512", "avx2", "generic"):
            print(f"compare_torch: --isa-paths: unknown path {isa!r}", file=sys.stderr)
            return 2
        e = dict(bench_env, MSSPLACE_ISA=isa)
        if isa != "avx512":
            e["OPENBLAS_CORETYPE"] = "Haswell"
        variants.append((isa, a.build_default or a.build, e))
    ms = {(v[0], r["name"]): [] for v in variants for r in rows}
    th = {r["name"]: [] for r in rows}
    err = {}
    for rep in range(a.reps):
        for r in rows:
            for col, build, venv in variants:
                key = (col, r["name"])
                if key not in err:
                    v, e = run_mssplace(build, r, a.min_time, venv, a.cpu_time)
                    if e:
                        err[key] = e
                    else:
                        ms[key].append(v)
            th[r["name"]].append(time_torch(r["torch"], a.min_time, a.cpu_time))
        print(f"# rep {rep + 1}/{a.reps} done", file=sys.stderr)
    if len(variants) > 1:
        return report_variants(a, rows, variants, ms, th, err)
    ms = {n: v for (c, n), v in ms.items()}
    err = {n: e for (c, n), e in err.items()}

    out = []
    print(f"{'name':44s} {'mssplace_ms':>12s} {'torch_ms':>10s} {'ratio':>7s}")
    for r in rows:
        n = r["name"]
        m = statistics.median(ms[n]) if ms[n] else None
        t = statistics.median(th[n])
        ratio = m / t if m is not None else None
        out.append({"name": n, "mssplace_ms": m, "torch_ms": t, "ratio": ratio,
                    "mssplace_samples": ms[n], "torch_samples": th[n]})
        ms_s = f"{m:12.3f}" if m is not None else f"{'n/a':>12s}"
        ra_s = f"{ratio:7.2f}" if ratio is not None else f"{'n/a':>7s}"
        print(f"{n:44s} {ms_s} {t:10.3f} {ra_s}" + (f"   ({err[n]})" if n in err else ""))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


def report_variants(a, rows, variants, ms, th, err):
    """The table with one time column per variant and its ratio to the native build's."""
    med = lambda xs: statistics.median(xs) if xs else None
    cols = [v[0] for v in variants]
    head = f"{'name':44s} {'mssplace_ms':>12s} {'torch_ms':>10s} {'ratio':>7s}"
    for c in cols[1:]:
        head += f" {c + '_ms':>12s} {c + '/native':>15s}"
    print(head)
    out = []
    for r in rows:
        n = r["name"]
        t = med(th[n])
        m = med(ms[("mssplace", n)])
        rec = {"name": n, "mssplace_ms": m, "torch_ms": t, "ratio": m / t if m is not None else None,
               "mssplace_samples": ms[("mssplace", n)], "torch_samples": th[n]}
        line = f"{n:44s} " + (f"{m:12.3f}" if m is not None else f"{'n/a':>12s}") + f" {t:10.3f} " + \
            (f"{m / t:7.2f}" if m is not None else f"{'n/a':>7s}")
        for c in cols[1:]:
            v = med(ms[(c, n)])
            rec[c + "_ms"], rec[c + "_samples"] = v, ms[(c, n)]
            rec[c + "_vs_native"] = v / m if v is not None and m else None
            line += (f" {v:12.3f}" if v is not None else f" {'n/a':>12s}") + \
                (f" {v / m:15.2f}" if v is not None and m else f" {'n/a':>15s}")
        errs = [f"{c}: {err[(c, n)]}" for c in cols if (c, n) in err]
        print(line + (f"   ({'; '.join(errs)})" if errs else ""))
        out.append(rec)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
