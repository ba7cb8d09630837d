#!/usr/bin/python3
"""Scaling study of rverepair: strong and weak scaling over threads and MPI ranks.

    scripts/scaling.py [--cli build/rverepair] [--out build/scaling_out] [--triangles 5000000]
                       [--threads 1,2,4] [--ranks 1,2] [--weak-triangles 1000000]
                       [--repeats 3] [--command repair] [--no-strong] [--no-weak] [--no-mpi]
    scripts/scaling.py --plot CSV [CSV ...] [--out DIR]     (plots only, several machines overlaid)

Strong scaling: one generated RVE (`rverepair generate --triangles N`, 5 M by default) repaired
with `rverepair -t T repair RVE -o OUT --json REPORT` for T in --threads (default 1, 2, 4, ... up to
the cores of this machine, and the core count itself), and with
`mpirun --oversubscribe --bind-to none -np K rverepair -t P repair ...` for K in --ranks (default as
threads) and P = --threads-per-rank (default 1) when mpirun exists.
Weak scaling: the RVE grows with the cores: `generate --triangles W*C` for C cores (W =
--weak-triangles, default 1 M per core), same thread and rank counts.

Every point is the best of --repeats runs (by the report's timings_s.total; the median is kept
too). The per-stage times come from the report's timings_s (read, bvh, broad, narrow, curves,
depth, self, repair_*, write, as stage_<name> columns; nested figures such as timings_s.mpi.* are
kept as mpi.<name> columns: mpi.ranks > 1 shows the run really was distributed). The
external wall time (process start, MPI start-up included) is recorded beside them, and the
report's resources.peak_memory_bytes (the largest rank's peak) as peak_memory_mb.

Speed-up: strong S(C) = T(1) / T(C); weak (scaled, Gustafson) S(C) = C * T(1) / T(C); ideal is C.
Efficiency E = S / C.

Writes into --out: scaling_<host>_<run>.csv (one row per point, the machine in every row),
scaling_<host>_<run>.json (the machine: hostname, nproc, CPU model, physical cores, memory, load
average before and after, tool and git version, mpirun version, the command lines), and
scaling_<host>_<run>_<study>.png per study (time, speed-up against ideal, efficiency, stage
breakdown). --plot redraws from CSV files, one curve per machine and mode, so the figures of every
machine the study ran on can be compared. Needs Debian's python3-matplotlib for the plots (the CSV
is written without it).
"""
import argparse
import csv
import datetime
import json
import os
import platform
import shutil
import socket
import statistics
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
AGGREGATES = {"total", "detect", "repair"}  # sums of other stages in timings_s


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def cores():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def default_counts(n):
    counts, c = [], 1
    while c < n:
        counts.append(c)
        c *= 2
    counts.append(n)
    return counts


def int_list(text):
    return [int(x) for x in text.split(",") if x.strip()]


def run_text(cmd):
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=30).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def machine_info(cli):
    info = {"hostname": socket.gethostname(), "nproc": cores(), "os_cpu_count": os.cpu_count(),
            "platform": platform.platform(), "python": sys.version.split()[0]}
    model, physical = "", set()
    phys_id = None
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                key, value = key.strip(), value.strip()
                if key == "model name" and not model:
                    model = value
                elif key == "physical id":
                    phys_id = value
                elif key == "core id":
                    physical.add((phys_id, value))
    except OSError:
        pass
    info["cpu_model"] = model or platform.processor()
    info["physical_cores"] = len(physical) or None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemTotal:"):
                    info["memory_gib"] = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    info["tool_version"] = run_text([cli, "--version"])
    info["git_commit"] = run_text(["git", "-C", REPO, "rev-parse", "--short", "HEAD"])
    info["git_modified_files"] = len(run_text(["git", "-C", REPO, "status", "--porcelain", "-uno"]).splitlines())
    mpirun = shutil.which("mpirun")
    info["mpirun"] = (run_text([mpirun, "--version"]).splitlines() or [""])[0] if mpirun else None
    return info


def mpi_env():
    env = dict(os.environ)
    if hasattr(os, "geteuid") and os.geteuid() == 0:  # OpenMPI refuses root unless told
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    return env


def flatten(timings, prefix=""):
    out = {}
    for k, v in timings.items():
        if isinstance(v, dict):
            out.update(flatten(v, prefix + k + "."))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[prefix + k] = float(v)
    return out


PIPELINE = ["read", "bvh", "broad", "narrow", "curves", "depth", "self", "repair", "write"]


def stage_order(name):
    for i, p in enumerate(PIPELINE):
        if name == p or name.startswith(p + "_"):
            return (i, name)
    return (len(PIPELINE), name)


def leaf_stages(stages):
    """Stage names that add up to the total (no aggregates, no nested figures)."""
    names = [k for k in stages if "." not in k and k not in AGGREGATES]
    return [k for k in names if not any(o.startswith(k + "_") for o in names)]


class Study:
    def __init__(self, args):
        self.a = args
        self.cli = os.path.abspath(args.cli)
        self.out = os.path.abspath(args.out)
        self.work = os.path.join(self.out, "work")
        os.makedirs(self.work, exist_ok=True)
        self.rows = []
        self.commands = []
        self.cache = {}
        self.mpirun = None if args.no_mpi else shutil.which("mpirun")

    def generate(self, triangles):
        path = os.path.join(self.work, "rve_%d.h5" % triangles)
        meta = os.path.join(self.work, "rve_%d.json" % triangles)
        if not os.path.exists(path) or not os.path.exists(meta):
            cmd = [self.cli, "-q", "generate", "--triangles", str(triangles), "-o", path, "--json", meta]
            log("generate: " + " ".join(cmd))
            subprocess.run(cmd, check=True)
        with open(meta) as f:
            m = json.load(f)
        return path, int(m.get("triangles", triangles)), int(m.get("tows", 0))

    def measure(self, rve, ranks, threads):
        """Best of --repeats runs (a point shared by several sweeps runs once)."""
        key = (rve, ranks, threads)
        if key not in self.cache:
            self.cache[key] = self.measure_now(rve, ranks, threads)
        return self.cache[key]

    def measure_now(self, rve, ranks, threads):
        report = os.path.join(self.work, "report.json")
        output = os.path.join(self.work, "out.h5")
        cmd = [self.cli, "-q", "-t", str(threads), self.a.command, rve, "--json", report]
        if self.a.command == "repair":
            cmd += ["-o", output]
        cmd += self.a.command_args.split()
        env = None
        if ranks > 1 or self.a.mpi_single:
            cmd = [self.mpirun, "--oversubscribe", "--bind-to", "none", "-np", str(ranks)] + \
                  self.a.mpirun_args.split() + cmd
            env = mpi_env()
        self.commands.append(" ".join(cmd))
        runs = []
        for r in range(self.a.repeats):
            if os.path.exists(report):
                os.remove(report)
            load = os.getloadavg()[0]
            t0 = time.perf_counter()
            p = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            wall = time.perf_counter() - t0
            stages = {}
            peak = None
            if os.path.exists(report):
                with open(report) as f:
                    j = json.load(f)
                stages = flatten(j.get("timings_s", {}))
                peak = j.get("resources", {}).get("peak_memory_bytes")  # the largest rank's
            total = stages.get("total", wall)
            log("  ranks %d threads %d run %d: exit %d, total %.3f s, wall %.3f s, load %.2f" %
                (ranks, threads, r + 1, p.returncode, total, wall, load))
            if p.returncode not in (0, 3):
                log("  " + p.stderr.strip().replace("\n", "\n  "))
            runs.append({"exit_code": p.returncode, "total_s": total, "wall_s": wall, "load_1m": load,
                         "stages": stages, "peak_memory_mb": None if peak is None else peak / 1e6})
        best = min(runs, key=lambda x: x["total_s"])
        best["median_total_s"] = statistics.median(x["total_s"] for x in runs)
        return best

    def sweep(self, study, mode, counts):
        base = None
        for c in counts:
            ranks, threads = (1, c) if mode == "threads" else (c, self.a.threads_per_rank)
            cores_used = ranks * threads
            tri = self.a.triangles if study == "strong" else self.a.weak_triangles * cores_used
            rve, actual, tows = self.generate(tri)
            log("%s scaling, %s: %d ranks x %d threads, %d triangles" % (study, mode, ranks, threads, actual))
            best = self.measure(rve, ranks, threads)
            if base is None:  # the first point is the reference
                base, base_cores = best["total_s"], cores_used
            if study == "strong":
                speedup = base_cores * base / best["total_s"]
            else:  # scaled: the work grew with the cores
                speedup = cores_used * base / best["total_s"]
            row = {"study": study, "mode": mode, "ranks": ranks, "threads_per_rank": threads,
                   "cores": cores_used, "triangles_requested": tri, "triangles": actual, "tows": tows,
                   "command": self.a.command, "repeats": self.a.repeats, "exit_code": best["exit_code"],
                   "total_s": round(best["total_s"], 6), "median_total_s": round(best["median_total_s"], 6),
                   "wall_s": round(best["wall_s"], 6), "speedup": round(speedup, 4),
                   "ideal_speedup": cores_used, "efficiency": round(speedup / cores_used, 4),
                   "load_1m": round(best["load_1m"], 2),
                   "peak_memory_mb": None if best["peak_memory_mb"] is None else round(best["peak_memory_mb"], 1)}
            for k, v in best["stages"].items():  # nested figures (mpi.ranks, ...) keep their dotted name
                row[k if "." in k else "stage_" + k] = round(v, 6)
            self.rows.append(row)

    def run(self):
        info = machine_info(self.cli)
        info["load_avg_start"] = os.getloadavg()
        started = datetime.datetime.now()
        run_id = started.strftime("%Y%m%d-%H%M%S")
        n = cores()
        threads = int_list(self.a.threads) if self.a.threads else default_counts(n)
        ranks = int_list(self.a.ranks) if self.a.ranks else default_counts(max(1, n // self.a.threads_per_rank))
        modes = [("threads", threads)]
        if self.mpirun:
            modes.append(("ranks", ranks))
        else:
            log("no mpirun (or --no-mpi): rank scaling skipped")
        for study in ["strong", "weak"]:
            if (study == "strong" and self.a.no_strong) or (study == "weak" and self.a.no_weak):
                continue
            for mode, counts in modes:
                self.sweep(study, mode, counts)
        info["load_avg_end"] = os.getloadavg()
        info["started"] = started.isoformat(timespec="seconds")
        info["seconds"] = round((datetime.datetime.now() - started).total_seconds(), 1)
        info["commands"] = self.commands
        info["arguments"] = vars(self.a)

        stem = os.path.join(self.out, "scaling_%s_%s" % (safe(info["hostname"]), run_id))
        machine_cols = {"run": run_id, "hostname": info["hostname"], "cpu_model": info["cpu_model"],
                        "nproc": info["nproc"], "physical_cores": info["physical_cores"],
                        "load_avg_start": "%.2f" % info["load_avg_start"][0]}
        rows = [dict(machine_cols, **r) for r in self.rows]
        write_csv(stem + ".csv", rows)
        with open(stem + ".json", "w") as f:
            # Paths of this machine as $OUT and $REPO, so the record can be kept and compared.
            text = json.dumps(info, indent=2)
            text = text.replace(os.path.abspath(self.out), "$OUT").replace(REPO, "$REPO")
            f.write(text + "\n")
        log("wrote %s.csv and %s.json" % (stem, stem))
        if not self.a.keep:
            for name in os.listdir(self.work):
                if name.startswith(("out.", "report.")):
                    os.remove(os.path.join(self.work, name))
        plot(stem, rows)


def safe(s):
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in s)


def write_csv(path, rows):
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow(r)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def num(row, key):
    v = row.get(key, "")
    try:
        return float(v)
    except (TypeError, ValueError):
        return 0.0


def plot(stem, rows):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        log("matplotlib missing (Debian: apt-get install python3-matplotlib, run with /usr/bin/python3): "
            "no plots")
        return
    for study in ["strong", "weak"]:
        srows = [r for r in rows if r["study"] == study]
        if not srows:
            continue
        curves = {}
        for r in srows:
            curves.setdefault((r["hostname"], r["run"], r["mode"]), []).append(r)
        fig, ax = plt.subplots(2, 2, figsize=(12, 8.5))
        max_cores = 1
        for (host, run, mode), pts in sorted(curves.items()):
            pts.sort(key=lambda r: num(r, "cores"))
            c = [num(r, "cores") for r in pts]
            max_cores = max(max_cores, max(c))
            label = "%s %s (%s)" % (host, mode, pts[0]["cpu_model"][:32])
            ax[0][0].plot(c, [num(r, "total_s") for r in pts], "o-", label=label)
            ax[0][1].plot(c, [num(r, "speedup") for r in pts], "o-", label=label)
            ax[1][0].plot(c, [num(r, "efficiency") for r in pts], "o-", label=label)
        ideal = sorted({num(r, "cores") for r in srows})
        ax[0][1].plot(ideal, ideal, "k--", label="ideal")
        ax[1][0].axhline(1.0, color="k", ls="--", label="ideal")
        for a, title, ylabel in [(ax[0][0], "time", "seconds (best of repeats)"),
                                 (ax[0][1], "speed-up" if study == "strong" else "scaled speed-up", "speed-up"),
                                 (ax[1][0], "efficiency", "speed-up / cores")]:
            a.set_title("%s scaling: %s" % (study, title))
            a.set_xlabel("cores (ranks x threads)")
            a.set_ylabel(ylabel)
            a.set_xscale("log", base=2)
            a.set_xticks(ideal)
            a.set_xticklabels(["%d" % c for c in ideal])
            a.grid(True, alpha=0.3)
            a.legend(fontsize=7)
        ax[1][0].set_ylim(0, 1.2)
        # Stage breakdown of every point of the first machine (stacked bars).
        host, run = sorted(curves)[0][:2]
        pts = [r for (h, rn, m), ps in sorted(curves.items(), key=lambda kv: kv[0][2] != "threads")
               if (h, rn) == (host, run) for r in ps]
        found = []
        for r in pts:
            found += [k[len("stage_"):] for k in r if k.startswith("stage_") and r[k] != "" and
                      k[len("stage_"):] not in found]
        stage_keys = sorted(leaf_stages(found), key=stage_order)
        colours = plt.get_cmap("tab20").colors
        x = list(range(len(pts)))
        bottom = [0.0] * len(pts)
        for i, s in enumerate(stage_keys):
            vals = [num(r, "stage_" + s) for r in pts]
            ax[1][1].bar(x, vals, bottom=bottom, label=s, color=colours[i % len(colours)])
            bottom = [b + v for b, v in zip(bottom, vals)]
        other = [max(0.0, num(r, "total_s") - b) for r, b in zip(pts, bottom)]
        if any(o > 1e-3 for o in other):
            ax[1][1].bar(x, other, bottom=bottom, label="other", color="lightgrey", hatch="//")
        ax[1][1].set_xticks(x)
        ax[1][1].set_xticklabels(["%s\n%dx%d" % (r["mode"], num(r, "ranks"), num(r, "threads_per_rank"))
                                  for r in pts], fontsize=8)
        ax[1][1].set_title("stages on %s (ranks x threads)" % host)
        ax[1][1].set_ylabel("seconds")
        ax[1][1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))  # beside the bars, not over them
        tri = sorted({int(num(r, "triangles")) for r in srows})
        fig.suptitle("rverepair %s, %s scaling, %s triangles" %
                     (srows[0]["command"], study, ", ".join("%.2g" % t for t in tri[:4])))
        fig.tight_layout()
        path = "%s_%s.png" % (stem, study)
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        log("wrote " + path)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--cli", default=os.path.join(REPO, "build", "rverepair"), help="the rverepair binary")
    p.add_argument("--out", default=os.path.join(REPO, "build", "scaling_out"),
                   help="folder for CSV, JSON, plots and the work files (default build/scaling_out)")
    p.add_argument("--triangles", type=int, default=5_000_000, help="strong scaling RVE size")
    p.add_argument("--weak-triangles", type=int, default=1_000_000, help="weak scaling triangles per core")
    p.add_argument("--threads", default="", help="thread counts, e.g. 1,2,4 (default 1,2,4.. and nproc)")
    p.add_argument("--ranks", default="", help="rank counts, e.g. 1,2 (default as threads)")
    p.add_argument("--threads-per-rank", type=int, default=1, help="threads of each rank in the rank sweep")
    p.add_argument("--mpirun-args", default="", help="extra mpirun arguments (one string)")
    p.add_argument("--mpi-single", action="store_true", help="run the 1-rank point under mpirun too")
    p.add_argument("--repeats", type=int, default=3, help="runs per point; the best counts")
    p.add_argument("--command", default="repair", choices=["repair", "detect"])
    p.add_argument("--command-args", default="",
                   help="extra options of the command (one string), e.g. \"--quality none --resolve none\"; "
                        "default: the command's defaults (repair: --quality all --resolve split)")
    p.add_argument("--no-strong", action="store_true")
    p.add_argument("--no-weak", action="store_true")
    p.add_argument("--no-mpi", action="store_true", help="skip the rank sweep")
    p.add_argument("--keep", action="store_true", help="keep the last output and report in OUT/work")
    p.add_argument("--plot", nargs="+", metavar="CSV", help="only plot these CSV files (machines overlaid)")
    a = p.parse_args()
    if a.plot:
        rows = [r for path in a.plot for r in read_csv(path)]
        os.makedirs(a.out, exist_ok=True)
        plot(os.path.join(a.out, "scaling_combined"), rows)
        return 0
    if not os.access(a.cli, os.X_OK):
        p.error("no rverepair at %s (build it, or pass --cli)" % a.cli)
    Study(a).run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
