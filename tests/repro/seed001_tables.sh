#!/usr/bin/env bash
# README's seed-001 tables come from the committed raw files: re-run summarize.py and studies.py on a copy of
# std-runner/docs/seed001/ (its runs/ and vqc-studies/) and require the same tables and CSVs, line for line.
# The scripts stamp the commit they ran at; that stamp is the one thing allowed to differ.
set -euo pipefail
here=$(cd "$(dirname "$0")/../.." && pwd)/std-runner/docs/seed001
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp -r "$here" "$tmp/seed001"
python3 "$tmp/seed001/summarize.py" "$tmp/seed001/runs" > /dev/null
python3 "$tmp/seed001/studies.py" > /dev/null
status=0
for f in summary.md summary.csv noise.csv studies.md studies.csv; do
    if ! diff <(sed 's/at commit [0-9a-f]*//' "$here/$f") <(sed 's/at commit [0-9a-f]*//' "$tmp/seed001/$f") > "$tmp/diff"; then
        echo "std-runner/docs/seed001/$f differs from what its script makes of the committed raw files:"
        head -20 "$tmp/diff"
        status=1
    fi
done
[ $status -eq 0 ] && echo "seed001: summary, noise and study tables reproduced from the committed runs"
exit $status
