# Shared by the CLI test scripts (sourced, not a test itself): ok/bad checks with the rule that a failed command
# exits non-zero, names the bad input on stderr and leaves no output file (and no temporary) behind.
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# ok NAME OUTPUT CMD...: must exit 0 and leave OUTPUT.
ok() {
  local name=$1 out=$2
  shift 2
  if ! "$@" >"$name.out" 2>"$name.err"; then fail "$name failed: $(cat "$name.err")"; return; fi
  [ -s "$out" ] || fail "$name wrote no $out"
}
# bad NAME PATTERN OUTPUT CMD...: must exit non-zero, say PATTERN on stderr, and leave no OUTPUT.
bad() {
  local name=$1 pattern=$2 out=$3
  shift 3
  rm -rf "$out"
  "$@" >"$name.out" 2>"$name.err"
  local rc=$?
  [ $rc -ne 0 ] || fail "$name exited 0"
  grep -qF -- "$pattern" "$name.err" || fail "$name: stderr lacks '$pattern': $(cat "$name.err")"
  [ ! -e "$out" ] || fail "$name left $out behind"
  find . -name '*.tmp' | grep -q . && fail "$name left a temporary file"
}
finish() {
  if [ "$failures" -ne 0 ]; then
    echo "$failures check(s) failed"
    exit 1
  fi
  echo "all checks passed"
}
