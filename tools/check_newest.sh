#!/usr/bin/env bash
# Do the newest releases still pass? Installs the project into a fresh virtual environment with
# only torch pinned (to the CPU build on disk; torchrl/tensordict float within pyproject.toml's
# ranges), prints what differs from constraints.txt, and runs the README's test command.
#   tools/check_newest.sh [pytest args...]      # e.g. tools/check_newest.sh -x
# Not part of CI (CI installs the pinned set); run it before regenerating constraints.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
python -m venv "$tmp/venv"
"$tmp/venv/bin/pip" install -q --upgrade pip
echo "torch==2.13.0" > "$tmp/torch.txt"
"$tmp/venv/bin/pip" install -q -c "$tmp/torch.txt" -e ".[test]"
"$tmp/venv/bin/pip" freeze --exclude-editable | LC_ALL=C sort -f > "$tmp/newest.txt"
echo "== versions that differ from constraints.txt (< pinned, > newest):"
diff <(grep -v '^#' constraints.txt | LC_ALL=C sort -f) "$tmp/newest.txt" || true
echo "== the test suite on the newest releases"
"$tmp/venv/bin/python" -m pytest -q -n auto --dist loadgroup -m "not slow" "$@"
