#!/bin/bash
# Quality of the shipped model's sampling settings on the held-out songs (models/split.toml),
# through the runtime: `pamd generate` (first 60 s, one thread) then `pamd eval`; prints the
# mean BAS, its chance level, beat-phase locking of the kinematic beats and of the pelvis's
# lowest points (strength and its chance level), PFC (and before its scaling by the root's
# peak acceleration), the root's rms acceleration (and its share above 10 Hz), pelvis flips
# (one-frame heading snaps, summed over the songs), diversity and the share of frames past
# the pose prior's threshold for each setting. The setting `truth` scores the recorded dances;
# generated settings get `pamd generate`'s beat sync unless they say `--no-beat-sync`.
#     cargo build --release -p pamd
#     lab/scripts/quality_sweep.sh [OUT_DIR] ["truth" "--steps 20 --guidance 1" ...]
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
pamd=${PAMD:-$root/target/release/pamd}
data=${DANCE_WITH_MELODY:-$root/../shared/data/dance-with-melody}
out=${1:-$root/target/quality-sweep}
shift || true
settings=("$@")
[ ${#settings[@]} -gt 0 ] || settings=("truth" "--steps 20 --guidance 2" "--steps 12 --guidance 2"
  "--steps 8 --guidance 2" "--steps 20 --guidance 1" "--steps 20 --guidance 3")
songs=$(sed -n 's/^heldout = \[\(.*\)\]/\1/p' "$root/models/split.toml" | tr -d '",')
[ -x "$pamd" ] || { echo "no pamd at $pamd (cargo build --release -p pamd)" >&2; exit 1; }
[ -d "$data" ] || { echo "no dance-with-melody data at $data" >&2; exit 1; }
mkdir -p "$out"
echo "| setting | BAS | chance | BAS - chance | kinematic lock (chance) | pelvis lock (chance) | PFC | PFC unscaled | root accel rms m/s² (above 10 Hz) | pelvis flips | diversity m | frames past the prior's threshold |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for setting in "${settings[@]}"; do
  tag=$(echo "$setting" | tr -d ' -')
  for s in $songs; do
    if [ "$setting" = truth ]; then
      cp "$data/$s.npz" "$out/$s-$tag.npz"
    else
      # shellcheck disable=SC2086
      "$pamd" generate "$data/$s.flac" -o "$out/$s-$tag.npz" --force $setting --length 60 --threads 1 >/dev/null 2>&1
    fi
    "$pamd" eval "$out/$s-$tag.npz" --music "$data/$s.flac" --length 60 --json > "$out/$s-$tag.json"
  done
  python3 - "$setting" "$out" "$tag" $songs <<'PY'
import json, sys
setting, out, tag, songs = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
rows = [json.load(open(f"{out}/{s}-{tag}.json")) for s in songs]
mean = lambda f: sum(f(r) for r in rows) / len(rows)
bas, chance = mean(lambda r: r["bas"]), mean(lambda r: r["bas_chance"])
past = mean(lambda r: r["plausibility"]["past_threshold"] / r["plausibility"]["frames"])
lock = lambda k, f: mean(lambda r: (r["phase_lock"][k] or {f: 0.0})[f])
locks = " | ".join(f"{lock(k, 'strength'):.3f} ({lock(k, 'chance'):.3f})" for k in ("kinematic", "pelvis"))
root = f"{mean(lambda r: r['root_accel_rms_m_s2']):.2f} ({100 * mean(lambda r: r['root_accel_above_10hz']):.0f}%)"
print(f"| {setting} | {bas:.3f} | {chance:.3f} | {bas - chance:+.3f} | {locks} | {mean(lambda r: r['pfc']):.3f} "
      f"| {mean(lambda r: r['pfc_unscaled']):.3f} | {root} | {sum(len(r['pelvis_flips']) for r in rows)} | {mean(lambda r: r['diversity_m']):.3f} | {100 * past:.1f}% |")
PY
done
