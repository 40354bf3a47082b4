#!/usr/bin/env bash
# An hour of `pamd live --sim --input` with its memory sampled: the status line (every 5 s
# to a log) and VmRSS every 10 s into RUN_DIR, then the table of lab/scripts/hour_report.py.
#
#     lab/scripts/hour_run.sh HOUR.wav RUN_DIR [pamd live options...]
set -euo pipefail
song=$1 run=$2
shift 2
pamd=${PAMD:-target/release/pamd}
mkdir -p "$run"
"$pamd" live --robot op3 --sim --input "$song" "$@" 2> "$run/status.log" &
pid=$!
while kill -0 "$pid" 2>/dev/null; do
    kb=$(awk '/VmRSS/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
    [ -n "$kb" ] && echo "$(date +%s.%N) $kb" >> "$run/rss.txt"
    sleep 10
done
wait "$pid"
"${PYTHON:-.venv/bin/python}" "$(dirname "$0")/hour_report.py" "$run"
