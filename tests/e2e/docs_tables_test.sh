#!/usr/bin/env bash
# The field reference tables of docs/jobs.md are generated from the declarations the daemon validates
# with: each block between <!-- fields:BLOCK --> and <!-- /fields --> must be exactly what
# `tensegrity spec --markdown BLOCK` prints. Usage: docs_tables_test.sh TENSEGRITYD TENSEGRITY [E2E_JSON]
# checks; docs_tables_test.sh --update TENSEGRITY rewrites docs/jobs.md.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
doc="$here/../../docs/jobs.md"
if [[ "${1:-}" == "--update" ]]; then
  update=1
  cli=$2
else
  update=0
  cli=$2
fi

# docs/jobs.md with every marked block regenerated.
regenerated=$(awk -v cli="$cli" '
  /^<!-- fields:[a-z_]+ -->$/ {
    print
    block = $0
    sub(/^<!-- fields:/, "", block)
    sub(/ -->$/, "", block)
    cmd = "\"" cli "\" spec --markdown " block
    while ((cmd | getline line) > 0) print line
    if (close(cmd) != 0) { print "docs_tables: " cmd " failed" > "/dev/stderr"; exit 1 }
    skipping = 1
    next
  }
  /^<!-- \/fields -->$/ { skipping = 0 }
  !skipping { print }
' "$doc")
grep -q '<!-- fields:' "$doc" || { echo "FAIL: no <!-- fields:BLOCK --> markers in $doc"; exit 1; }

if ((update)); then
  printf '%s\n' "$regenerated" >"$doc"
  echo "docs_tables: $doc updated"
  exit 0
fi
if ! diff -u "$doc" <(printf '%s\n' "$regenerated"); then
  echo "FAIL: docs/jobs.md's field tables differ from the declarations; update them with:"
  echo "  bash tests/e2e/docs_tables_test.sh --update $cli"
  exit 1
fi
echo "PASS: docs/jobs.md's field tables match the declarations"
