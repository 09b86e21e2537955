#!/usr/bin/env bash
# `train` under mpirun -np 2 (CTest dist.train_mpi): a run saved and resumed ends with the
# weights of an uninterrupted one bit for bit; resuming on another rank count continues and says
# so; bad input (env count not divisible by the ranks, another env count on resume) is a clear
# error and a non-zero exit of the whole job.
#   tests/dist/train_mpi.sh TRAIN [MPIRUN=mpirun]
set -uo pipefail
train=$1
mpirun=${2:-mpirun}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
np() { local k=$1; shift; "$mpirun" -np "$k" --oversubscribe "$train" "$@"; }
args=(--method wmloco --terrain stairs --threads 1 --seed 3 --no-eval
      --set env.num_envs=4 --set ppo.steps_per_env=4 --set ppo.mini_batches=2
      --set ppo.learning_epochs=1 --set env.terrain.rows=2 --set train.save_interval=1
      --set rssm.deter=32 --set rssm.hidden=32 --set rssm.decoder_hidden=32
      --set actor.expert_hidden=32 --set critic.expert_hidden=32 --set amp.hidden=32)
failed=0
result() {  # result OK|FAIL WHAT LOG
  if [[ $1 == OK ]]; then echo "ok: $2"; else echo "FAILED: $2"; cat "$3"; failed=1; fi
}
expect() {  # expect WHAT LOG WANT PATTERN STATUS: WANT 0 (success) or 1 (failure), and PATTERN
  local what=$1 log=$2 want=$3 pattern=$4 got=1
  [[ $5 == 0 ]] && got=0
  if [[ $want == "$got" ]] && grep -q -- "$pattern" "$log"; then
    result OK "$what" "$log"
  else
    result FAIL "$what (exit $5)" "$log"
  fi
}

np 2 "${args[@]}" --iterations 3 --run-dir "$work/straight" > "$work/straight.log" 2>&1
expect "2 ranks train 3 iterations" "$work/straight.log" 0 "on 2 ranks" $?
np 2 "${args[@]}" --iterations 1 --run-dir "$work/resumed" > "$work/resumed.log" 2>&1
cp -r "$work/resumed" "$work/other_ranks"
np 2 "${args[@]}" --iterations 3 --run-dir "$work/resumed" --resume >> "$work/resumed.log" 2>&1
expect "2 ranks resume" "$work/resumed.log" 0 "resumed" $?
if cmp -s "$work/straight/checkpoint/tensors.bin" "$work/resumed/checkpoint/tensors.bin" &&
   [[ -f $work/resumed/checkpoint/rank1/runner_state.bin ]]; then
  result OK "the resumed run's final checkpoint is the uninterrupted run's, bit for bit" /dev/null
else
  result FAIL "the resumed run's final checkpoint differs from the uninterrupted run's" \
    "$work/resumed.log"
fi

np 1 "${args[@]}" --iterations 2 --run-dir "$work/other_ranks" --resume > "$work/other.log" 2>&1
expect "a 2-rank checkpoint resumes on 1 rank, saying the episodes restart" "$work/other.log" 0 \
  "resuming a checkpoint of 2 rank(s) on 1" $?

np 2 "${args[@]}" --iterations 1 --run-dir "$work/bad" --set env.num_envs=3 > "$work/bad.log" 2>&1
expect "3 envs on 2 ranks: a clear error, non-zero exit" "$work/bad.log" 1 \
  "env.num_envs = 3 does not divide into the 2 ranks" $?
np 2 "${args[@]}" --iterations 3 --run-dir "$work/resumed" --resume --set env.num_envs=8 \
  > "$work/bad_resume.log" 2>&1
expect "resuming 4 envs as 8: a clear error, non-zero exit" "$work/bad_resume.log" 1 \
  "a run of 4 envs" $?

if ((failed == 0)); then echo "train under mpirun: all ok"; else exit 1; fi
