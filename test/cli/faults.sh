#!/usr/bin/env bash
# Resource faults from the command line (docs/bad-inputs.md, rows R11–R14): an optimize interrupted by SIGINT or
# SIGTERM leaves valid outputs and a checkpoint that resumes; a second Ctrl-C kills at once but the last checkpoint
# survives; two processes filling one empty kernel cache at once both succeed and leave a cache a third process
# loads. Usage: faults.sh HOLOCL WORKDIR
set -u
holocl=$1
work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
source "$(dirname "${BASH_SOURCE[0]}")/lib.bash"

# fault ID: names the catalogue row the checks below it belong to (test_bad_inputs checks every row has a test).
fault() { echo "== $1: $2"; }

run_args=(optimize --builtin layers --size 32x48 --views 3 --pupils 2 --probe-every 0 --no-eval)
# Waits up to 300 s for FILE to exist, or for PID to end.
wait_for() {
  local file=$1 pid=$2
  for _ in $(seq 3000); do
    [ -e "$file" ] && return 0
    kill -0 "$pid" 2>/dev/null || return 1
    sleep 0.1
  done
  return 1
}
# interrupted SIGNAL NAME: starts a long optimize, signals it once its first checkpoint exists, checks the outputs.
interrupted() {
  local sig=$1 name=$2
  "$holocl" "${run_args[@]}" --iterations 1000000 --checkpoint "$name.ck" --checkpoint-every 3 --out "$name" \
    >"$name.out" 2>"$name.err" &
  local pid=$!
  wait_for "$name.ck" $pid || fail "$name: no checkpoint appeared: $(cat "$name.err")"
  sleep 0.5
  kill -"$sig" $pid
  wait $pid
  local rc=$?
  [ $rc -eq 130 ] || fail "$name: exit code $rc after SIG$sig, expected 130"
  grep -q "stopped (interrupted)" "$name.err" || fail "$name: no 'stopped (interrupted)' on stderr"
  for f in phase.exr slm_R.png slm_G.png slm_B.png metrics.json convergence.csv; do
    [ -s "$name/$f" ] || fail "$name: no $f after SIG$sig"
  done
  grep -q '"stop_reason": "interrupted"' "$name/metrics.json" || fail "$name: metrics.json lacks the stop reason"
  ok "$name.view" "$name.v.exr" "$holocl" view --phase "$name/phase.exr" --pupil x=1,y=0,z=5,d=6 --out "$name.v.exr"
  local done_it
  done_it=$(grep -o '"iterations": [0-9]*' "$name/metrics.json" | grep -o '[0-9]*$')
  [ "${done_it:-0}" -ge 1 ] || fail "$name: no iterations recorded"
  # The checkpoint holds the last iteration (written at the end as well): resume continues from exactly there.
  ok "$name.resume" "$name.r/metrics.json" "$holocl" "${run_args[@]}" --iterations $((done_it + 2)) \
    --resume "$name.ck" --out "$name.r"
  grep -q "resumed at iteration $done_it " "$name.resume.err" || fail "$name: resume did not start at $done_it"
  grep -q '"iterations": '$((done_it + 2)) "$name.r/metrics.json" || fail "$name: the resumed run did not finish"
  find . -name '*.tmp' | grep -q . && fail "$name left a temporary file"
}

fault R11 "SIGINT stops an optimize cleanly"
interrupted INT sigint
fault R12 "SIGTERM stops an optimize cleanly"
interrupted TERM sigterm

fault R13 "a second SIGINT kills at once; the last checkpoint and every file already written survive"
# With a long final evaluation, the second SIGINT lands while the outputs are being produced.
"$holocl" optimize --builtin layers --size 32x48 --views 3 --pupils 2 --probe-every 0 --eval-count 400 \
  --iterations 1000000 --checkpoint twice.ck --checkpoint-every 2 --out twice >twice.out 2>twice.err &
pid=$!
wait_for twice.ck $pid || fail "R13: no checkpoint appeared"
sleep 0.3
kill -INT $pid
wait_for twice/phase.exr $pid
sleep 0.2
kill -INT $pid 2>/dev/null
wait $pid
rc=$?
[ $rc -eq 130 ] || fail "R13: exit code $rc after two SIGINTs, expected 130"
grep -q "^wrote" twice.out && fail "R13: the run finished before the second SIGINT; the check proves nothing"
ok twice.view twice.v.exr "$holocl" view --phase twice/phase.exr --pupil d=4 --out twice.v.exr
ok twice.resume twice.r/metrics.json "$holocl" "${run_args[@]}" --iterations 1000 --time-budget 0.5 \
  --resume twice.ck --out twice.r
grep -q "resumed at iteration" twice.resume.err || fail "R13: the surviving checkpoint did not resume"

fault R14 "two processes fill one empty kernel cache at once"
# VkFFT: its results do not depend on planning (FFTW_MEASURE may pick another algorithm per process, and so differ in
# the last bits), so equal images mean equal kernels.
echo '{"slm": {"rows": 32, "cols": 48}}' >optics.json
ok cache.phase phase.exr "$holocl" phase --optics optics.json --out phase.exr
for round in 1 2 3; do
  cache=$PWD/cache$round
  rm -rf "$cache"
  HOLOCL_CACHE_DIR=$cache "$holocl" view --phase phase.exr --pupil x=1,y=-1,z=4,d=5 --fft vkfft --out a$round.exr \
    >a$round.out 2>a$round.err &
  pa=$!
  HOLOCL_CACHE_DIR=$cache "$holocl" view --phase phase.exr --pupil x=1,y=-1,z=4,d=5 --fft vkfft --out b$round.exr \
    >b$round.out 2>b$round.err &
  pb=$!
  wait $pa || fail "R14 round $round: first process failed: $(cat a$round.err)"
  wait $pb || fail "R14 round $round: second process failed: $(cat b$round.err)"
  cmp -s a$round.exr b$round.exr || fail "R14 round $round: the two processes computed different images"
  find "$cache" -name '*.tmp' | grep -q . && fail "R14 round $round: a temporary file was left in the cache"
  [ "$(find "$cache" -name '*.bin' | wc -l)" -ge 1 ] || fail "R14 round $round: nothing was cached"
  # A third process loads every entry as it is: a damaged entry would be rebuilt and rewritten (newer mtime).
  touch marker
  sleep 0.1
  HOLOCL_CACHE_DIR=$cache "$holocl" view --phase phase.exr --pupil x=1,y=-1,z=4,d=5 --fft vkfft --out c$round.exr \
    >c$round.out 2>c$round.err || fail "R14 round $round: third process failed"
  cmp -s a$round.exr c$round.exr || fail "R14 round $round: the cached kernels computed another image"
  [ -z "$(find "$cache" -name '*.bin' -newer marker)" ] || fail "R14 round $round: a cache entry had to be rebuilt"
done

finish
