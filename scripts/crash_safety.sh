#!/usr/bin/env bash
# Crash safety of training: kills `train` with SIGKILL at KILLS random moments (some inside a
# checkpoint write), resumes it after each, and checks that the final checkpoint equals an
# uninterrupted run's bit for bit (reference stepper, 1 thread). Then, as root, fills a small
# tmpfs during a save: the error must be clear and the previous checkpoint intact.
#
#   scripts/crash_safety.sh [KILLS=50] [BUILD_DIR=build] [MODEL=default|small]
#
# MODEL=default is the paper's WM-LOCO network (a checkpoint of ~80 MB, whose write takes long
# enough to be hit); small is the smoke-test network (seconds; what CTest runs). Prints one
# summary line per check and exits non-zero when one fails.
set -euo pipefail
kills=${1:-50}
build=${2:-build}
model=${3:-default}
train=$(realpath "$build/examples/train")
work=$(mktemp -d)
trap 'mountpoint -q "$work/full" 2>/dev/null && umount "$work/full"; [[ -n ${KEEP:-} ]] && echo "kept $work" || rm -rf "$work"' EXIT

args=(--method wmloco --terrain stairs --threads 1 --seed 3 --no-eval
      --set env.num_envs=4 --set ppo.steps_per_env=8 --set ppo.mini_batches=2
      --set env.terrain.rows=2 --set train.save_interval=1)
if [[ $model == small ]]; then
  iterations=40
  args+=(--set rssm.deter=32 --set rssm.hidden=32 --set rssm.decoder_hidden=32
         --set actor.expert_hidden=32 --set critic.expert_hidden=32 --set amp.hidden=32)
  max_delay_ms=1500
else
  iterations=150
  max_delay_ms=4000
fi
args+=(--iterations "$iterations")

checkpoint_iteration() {  # the iteration of DIR's restorable checkpoint, or 0 (none yet)
  local f
  for f in "$1/checkpoint/state.json" "$1/checkpoint.prev/state.json"; do
    if [[ -f $f ]]; then sed -n 's/^ *"iteration": \([0-9]*\).*/\1/p' "$f"; return; fi
  done
  echo 0
}

echo "crash safety: $kills kills, $iterations iterations, model $model ($train)"
"$train" "${args[@]}" --run-dir "$work/reference" > "$work/reference.log" 2>&1

run=$work/killed
done_kills=0 inside_write=0 fallbacks=0 attempts=0
while (( done_kills < kills )); do
  attempts=$((attempts + 1))
  if (( $(checkpoint_iteration "$run") == 0 )); then
    rm -rf "$run"  # killed before its first checkpoint: start again
    "$train" "${args[@]}" --run-dir "$run" >> "$work/killed.log" 2>&1 &
  else
    "$train" "${args[@]}" --run-dir "$run" --resume >> "$work/killed.log" 2>&1 &
  fi
  pid=$!
  sleep "$(awk -v s="$RANDOM" -v m="$max_delay_ms" 'BEGIN { srand(s); printf "%.3f", rand() * m / 1000 }')"
  if kill -9 "$pid" 2>/dev/null; then
    wait "$pid" 2>/dev/null || true
    # a kill before the first checkpoint leaves nothing to resume: it does not count (the next
    # start begins afresh), so the final resume below always has a checkpoint to restore
    (( $(checkpoint_iteration "$run") == 0 )) && continue
    done_kills=$((done_kills + 1))
    [[ -d $run/checkpoint.tmp ]] && inside_write=$((inside_write + 1))
  else
    wait "$pid" || { echo "FAIL: train exited with an error after $done_kills kills"; tail -20 "$work/killed.log"; exit 1; }
    # it finished before the kill: start over so that every kill lands on a running process
    rm -rf "$run"
  fi
done
"$train" "${args[@]}" --run-dir "$run" --resume >> "$work/killed.log" 2>&1 ||
  { echo "FAIL: the final resume failed"; tail -20 "$work/killed.log"; exit 1; }
fallbacks=$(grep -c "restoring the previous one" "$work/killed.log" || true)

status=0
for f in tensors.bin state.json env_state.bin; do
  if cmp -s "$work/reference/checkpoint/$f" "$run/checkpoint/$f"; then
    echo "  $f: identical to the uninterrupted run's"
  else
    echo "FAIL: $f differs from the uninterrupted run's"
    status=1
  fi
done
# the log holds each iteration once, in order, with the uninterrupted run's values (timings aside)
strip() { cut -d, -f1,2,5- "$1"; }
if diff -q <(strip "$work/reference/log.csv") <(strip "$run/log.csv") > /dev/null; then
  echo "  log.csv: the uninterrupted run's rows (timings aside)"
else
  echo "FAIL: log.csv differs from the uninterrupted run's"
  status=1
fi
echo "kills: $done_kills of $attempts starts, $inside_write inside a checkpoint write," \
     "$fallbacks resumes from checkpoint.prev; final weights $([[ $status == 0 ]] && echo exact || echo DIFFER)"

# a full disk during a save: a clear error, the previous checkpoint intact and restorable
if [[ $(id -u) == 0 ]] && command -v mount > /dev/null; then
  size_kb=$(du -sk "$work/reference/checkpoint" | cut -f1)
  mkdir -p "$work/full"
  if mount -t tmpfs -o size=$((size_kb * 5 / 2 + 64))k tmpfs "$work/full" 2>/dev/null; then
    set +e
    "$train" "${args[@]}" --run-dir "$work/full/run" > "$work/full.log" 2>&1
    code=$?
    set -e
    saved=$(checkpoint_iteration "$work/full/run")
    cp -r "$work/full/run" "$work/after_full"
    umount "$work/full"
    if (( code != 0 )) && grep -q "No space left on device" "$work/full.log" && (( saved > 0 )) &&
       "$train" "${args[@]}" --iterations "$saved" --run-dir "$work/after_full" --resume > /dev/null 2>&1; then
      echo "disk full: '$(grep -o "writing '[^']*' failed[^;]*" "$work/full.log" | head -1)'," \
           "exit $code; the checkpoint of iteration $saved restores"
    else
      echo "FAIL: disk full: exit $code, checkpoint iteration $saved"; tail -5 "$work/full.log"
      status=1
    fi
  else
    echo "disk full: skipped (cannot mount a tmpfs here)"
  fi
else
  echo "disk full: skipped (needs root to mount a tmpfs)"
fi
exit $status
