#!/usr/bin/env bash
# Runs every benchmark program (BUILD/drivers/bench/bench_*) and collects what
# each prints into one folder, with the machine it ran on.
#
#   scripts/bench.sh [--build DIR] [--texgen DIR] [--out DIR] [--only a,b] [--list]
#
#   --build   the build folder (default: build/ of this repository)
#   --texgen  the TexGen data folder, given as the first argument to the
#             programs that take one (those whose source names TEXGEN_DIR in
#             its usage); default ../shared/data/texgen beside the repository
#   --out     where the outputs go (default BUILD/bench_out/<host>-<date>-<time>)
#   --only    run only these programs (names without bench_, comma-separated)
#   --list    print the programs and the arguments they would get, run nothing
#
# Per program: OUT/<name>.txt (stdout and stderr), and for Google Benchmark
# programs OUT/<name>.json (--benchmark_out). OUT/summary.txt lists exit code
# and seconds of each; OUT/machine.txt names the machine. Exit code: 0 when
# every program succeeded, 1 otherwise (the others still run).
set -u

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build="$repo/build"
texgen="$(cd "$repo/.." && pwd)/shared/data/texgen"
out=""
only=""
list=0
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build=$2; shift 2 ;;
    --texgen) texgen=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    --list) list=1; shift ;;
    -h|--help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "bench.sh: unknown argument $1 (see --help)" >&2; exit 1 ;;
  esac
done

build=$(cd "$build" 2>/dev/null && pwd) || { echo "bench.sh: no build folder" >&2; exit 1; }
bench_dir="$build/drivers/bench"
shopt -s nullglob
programs=("$bench_dir"/bench_*)
if [ ${#programs[@]} -eq 0 ]; then
  echo "bench.sh: no bench_* programs in $bench_dir (build with scripts/build.sh first)" >&2
  exit 1
fi
[ -n "$out" ] || out="$build/bench_out/$(hostname)-$(date +%Y%m%d-%H%M%S)"

# The arguments of one program: the TexGen folder when its source asks for
# one, and a JSON output file when it is a Google Benchmark program.
args_of() {
  local name=$1 src="$repo/drivers/bench/$1.cpp"
  local -a a=()
  if [ -f "$src" ] && grep -q 'TEXGEN_DIR' "$src"; then a+=("$texgen"); fi
  if [ -f "$src" ] && grep -qE 'BENCHMARK_MAIN|benchmark::Initialize' "$src"; then
    a+=("--benchmark_out=$out/$name.json" "--benchmark_out_format=json")
  fi
  printf '%s\n' "${a[@]}"
}

selected() {
  [ -z "$only" ] && return 0
  case ",$only," in *",$1,"*) return 0 ;; esac
  return 1
}

if [ $list -eq 1 ]; then
  for p in "${programs[@]}"; do
    name=${p##*/bench_}
    selected "$name" || continue
    mapfile -t a < <(args_of "$name")
    echo "bench_$name ${a[*]}"
  done
  exit 0
fi

for n in ${only//,/ }; do
  [ -x "$bench_dir/bench_$n" ] || echo "bench.sh: no program bench_$n in $bench_dir" >&2
done

needs_texgen=0
for p in "${programs[@]}"; do
  name=${p##*/bench_}
  selected "$name" || continue
  grep -q 'TEXGEN_DIR' "$repo/drivers/bench/$name.cpp" 2>/dev/null && needs_texgen=1
done
if [ $needs_texgen -eq 1 ] && [ ! -d "$texgen" ]; then
  echo "bench.sh: no TexGen data at $texgen (pass --texgen DIR)" >&2
  exit 1
fi

mkdir -p "$out"
{
  echo "host: $(hostname)"
  echo "date: $(date -Iseconds)"
  echo "nproc: $(nproc)"
  echo "cpu: $(grep -m1 'model name' /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ //')"
  echo "memory: $(grep -m1 MemTotal /proc/meminfo 2>/dev/null | awk '{printf "%.1f GiB", $2/1048576}')"
  echo "load average: $(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null)"
  echo "commit: $(git -C "$repo" rev-parse --short HEAD 2>/dev/null)"
  echo "build: $build"
  echo "texgen: $texgen"
} > "$out/machine.txt"

status=0
: > "$out/summary.txt"
for p in "${programs[@]}"; do
  name=${p##*/bench_}
  selected "$name" || continue
  [ -x "$p" ] || continue
  mapfile -t a < <(args_of "$name")
  echo "== bench_$name ${a[*]}" >&2
  start=$(date +%s.%N)
  "$p" "${a[@]}" > "$out/$name.txt" 2>&1
  rc=$?
  end=$(date +%s.%N)
  secs=$(awk -v s="$start" -v e="$end" 'BEGIN { printf "%.1f", e - s }')
  printf 'bench_%-16s exit %d  %8s s\n' "$name" "$rc" "$secs" | tee -a "$out/summary.txt" >&2
  [ $rc -eq 0 ] || status=1
done
echo "outputs in $out" >&2
exit $status
