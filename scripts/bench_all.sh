#!/usr/bin/env bash
# Every lookup benchmark on every grid there is here, and a whole forecast, as ratios against a stored baseline.
#
# Usage:  bash scripts/bench_all.sh [--refresh] [--no-forecast]
#
# Runs scripts/roofline.py --quick (stage 1, one-shot, two-stage; 1 and all threads) on the default grid,
# on every named grid that is built here (memforecast grids list), and on in-memory grids of the shapes
# of wide-q and modes-22 (synthetic:NAME; the real ones are built on demand, minutes of CPU each), then
# times `memforecast forecast --years 4 10 --no-progress` as a whole process (/usr/bin/time -v: wall,
# CPU seconds, peak RSS). It prints one table: each figure now, in the baseline, and their ratio
# (> 1 is better for rates, < 1 for times and memory), flagged SLID when a rate per CPU-second falls
# below 0.85x or the forecast's CPU seconds or peak RSS rise above 1.15x the baseline (this machine's
# noise is ~10 %: rerun before acting). Wall-clock figures (and the triad and FMA peak) are printed,
# not judged: on a shared machine they follow the other jobs.
#
# The baseline is scripts/baselines/<cpu-key>.json, one file per CPU (key: vendor-model-family-model-ISA,
# printed first). A CPU without a file gets the table without ratios, and the line saying so.
# --refresh writes the file from this run (quote the old and new in the commit that refreshes it:
# a baseline moves only when a change is meant to move it). Takes 3-5 minutes on 2 cores.
#
# Environment: PYTHON (default: python on PATH); MEMFORECAST_THREADS etc. as for memforecast.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
PYTHON="${PYTHON:-python}"
refresh=0
forecast=1
for arg in "$@"; do
  case "$arg" in
    --refresh) refresh=1 ;;
    --no-forecast) forecast=0 ;;
    -h|--help) sed -n '2,23p' "$0"; exit 0 ;;
    *) echo "bench_all.sh: unknown argument $arg (give --refresh, --no-forecast)" >&2; exit 2 ;;
  esac
done
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

grids="$("$PYTHON" - <<'EOF'
import os
from memforecast.grid import registry
built = [n for n in registry.names() if n != "default" and os.path.exists(registry.get(n).path)]
print(" ".join(["default"] + built + ["synthetic:wide-q", "synthetic:modes-22"]))
EOF
)"
first=1
for grid in $grids; do
  echo "== roofline.py --quick --grid $grid" >&2
  extra=()
  [ "$grid" = default ] || extra=(--grid "$grid")
  [ $first = 1 ] || extra+=(--no-machine)
  "$PYTHON" "$here/roofline.py" --quick --no-previous "${extra[@]}" --json "$work/lookup-${grid//[:\/]/_}.json" >&2
  first=0
done
if [ $forecast = 1 ]; then
  echo "== memforecast forecast --years 4 10 (whole process)" >&2
  /usr/bin/time -v "$PYTHON" -m memforecast forecast --years 4 10 --out "$work/forecast" --no-progress \
    >"$work/forecast.out" 2>"$work/forecast.time" || { cat "$work/forecast.time" >&2; exit 1; }
fi

"$PYTHON" - "$work" "$here/baselines" "$refresh" <<'EOF'
import glob, json, os, re, sys
work, base_dir, refresh = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
now = {}
machine = None
for path in sorted(glob.glob(os.path.join(work, "lookup-*.json"))):
    r = json.load(open(path))
    machine = machine or r
    g = r["grid"]
    for case in ("stage1_1", "stage1_all", "oneshot_1", "oneshot_all", "twostage_1", "twostage_all"):
        rate = r["rates"][case]
        now[f"{g} {case} per CPU-s"] = (rate["per_cpu_s"], "rate")
        now[f"{g} {case} best wall"] = (rate["best"], "info")
for key in ("triad_1", "triad_all", "peak_f32"):
    if machine and key in machine:
        now[f"machine {key}"] = (machine[key], "info")
timing = os.path.join(work, "forecast.time")
if os.path.exists(timing):
    text = open(timing).read()
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", text).group(1)
    seconds = sum(float(p) * 60 ** i for i, p in enumerate(reversed(wall.split(":"))))
    user = float(re.search(r"User time \(seconds\): (\S+)", text).group(1))
    system = float(re.search(r"System time \(seconds\): (\S+)", text).group(1))
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", text).group(1)) * 1024
    now["forecast --years 4 10 wall s"] = (seconds, "info")
    now["forecast --years 4 10 CPU s"] = (user + system, "cost")
    now["forecast --years 4 10 peak RSS MB"] = (rss / 1e6, "cost")
key, cpu = machine["cpu_key"], machine["cpu"]
path = os.path.join(base_dir, f"{key}.json")
baseline = json.load(open(path)) if os.path.exists(path) else None
print(f"CPU {cpu}, key {key}; threads {machine['threads']}; commit {machine.get('commit', '?')}")
if baseline is None:
    print(f"no baseline for this CPU ({path}): figures only; `bash scripts/bench_all.sh --refresh` stores them")
else:
    print(f"baseline {os.path.basename(path)}: commit {baseline['commit']}, measured {baseline['date']}")
print(f"{'figure':48s} {'now':>10s} {'baseline':>10s} {'ratio':>7s}")
slid = 0
for name, (value, kind) in now.items():
    old = None if baseline is None else baseline["figures"].get(name)
    if old is None:
        print(f"{name:48s} {value:10.4g} {'-':>10s} {'-':>7s}")
        continue
    ratio = value / old
    bad = (ratio < 0.85) if kind == "rate" else (ratio > 1.15) if kind == "cost" else False
    slid += bad
    print(f"{name:48s} {value:10.4g} {old:10.4g} {ratio:7.2f}{'  SLID' if bad else ''}")
if baseline is not None:
    print(f"{slid} figures slid beyond the noise band (rates per CPU-second < 0.85x, CPU seconds and memory "
          f"> 1.15x; wall-clock figures and the machine's are shown, not judged: they follow the other jobs)")
if refresh:
    import datetime
    os.makedirs(base_dir, exist_ok=True)
    record = {"cpu": cpu, "cpu_key": key, "threads": machine["threads"], "commit": machine.get("commit", "?"),
              "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
              "how": "bash scripts/bench_all.sh --refresh",
              "figures": {name: value for name, (value, _) in now.items()}}
    with open(path, "w") as f:
        json.dump(record, f, indent=1, sort_keys=True)
        f.write("\n")
    print(f"wrote {path}")
EOF
