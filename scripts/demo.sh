#!/usr/bin/env bash
# README's main command: installs what is missing, builds, generates the
# built-in default RVE (a 3D orthogonal weave of about 1 M triangles whose tows
# interpenetrate) and repairs it, printing the report. Outputs in demo_out/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/build.sh
out=${DEMO_OUT:-demo_out}
mkdir -p "$out"
cli=build/rverepair
"$cli" generate --preset default -o "$out/default_rve.h5"
"$cli" check "$out/default_rve.h5" --json "$out/check.json" > "$out/check.txt"
echo "check: every tow validated (table in $out/check.txt)"
set +e
"$cli" repair "$out/default_rve.h5" -o "$out/default_rve_repaired.h5" --json "$out/repair.json"
rc=$?
set -e
echo "repaired RVE: $out/default_rve_repaired.h5 (open $out/default_rve_repaired.xmf in ParaView)"
echo "report: $out/repair.json (exit code $rc)"
exit $rc
