#!/usr/bin/env bash
# Regenerate constraints.txt: install the project with its test and docs extras into a fresh venv
# at the newest versions pip resolves, and pin every package installed there (pip freeze style).
# Then run `bash .ci/run`, which installs with the new pins and tests them, before committing.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 -m venv "$tmp/venv"
"$tmp/venv/bin/pip" install -q -U -e '.[test,docs]'
python_version=$("$tmp/venv/bin/python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
{
    echo "# Tested versions of every package that \`pip install -e '.[test,docs]'\` installs"
    echo "# (the full transitive set; Python $python_version, Linux x86_64). The README's commands and"
    echo "# CI install with \`-c constraints.txt\`; CI also runs the quick tests on the newest releases."
    echo "# Regenerate with: bash tools/update_constraints.sh (then run bash .ci/run)."
    "$tmp/venv/bin/pip" freeze --exclude-editable
} > constraints.txt.tmp
mv constraints.txt.tmp constraints.txt
echo "constraints.txt: $(grep -c '==' constraints.txt) packages pinned"
