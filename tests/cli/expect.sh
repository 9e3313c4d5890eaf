# Sourced by the CLI test scripts: `expect CODE DESCRIPTION -- COMMAND...`
# runs COMMAND, checks its exit code and counts failures in $fails; its
# output goes to $tmp/out (the caller makes $tmp).
fails=0
expect() {
  local want=$1 what=$2
  shift 3
  "$@" >"$tmp/out" 2>&1
  local got=$?
  if [ "$got" -ne "$want" ]; then
    echo "FAIL: $what: exit $got, expected $want"
    sed 's/^/    /' "$tmp/out" | tail -8
    fails=$((fails + 1))
  else
    echo "ok:   $what (exit $got)"
  fi
}
