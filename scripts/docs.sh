#!/usr/bin/env bash
# Set up the environment (as scripts/test.sh does) and build the documentation site.
#
#   bash scripts/docs.sh                 # build into site/ (mkdocs build --strict)
#   bash scripts/docs.sh serve           # live preview on http://127.0.0.1:8000
#   bash scripts/docs.sh -d /tmp/site    # extra arguments go to mkdocs
#
# The build is strict: a broken link or anchor, a missing API cross-reference and an
# executed page (tutorial, environment figure) that raises all fail it. Executed pages
# run on the coarse test config in a temporary ROM cache (docs/_gen/hooks.py; set
# HSV_GYM_DOCS_CACHE to reuse a folder). The test suite builds the site too
# (tests/test_docs.py), so `bash scripts/test.sh` and CI check it.
set -euo pipefail

# shellcheck source=scripts/test.sh
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/test.sh"
hsv_gym_setup
# MkDocs 1.x plugins print a banner about a future MkDocs 2; it does not concern this build
export DISABLE_MKDOCS_2_WARNING=true NO_MKDOCS_2_WARNING=1

if [[ "${1:-}" == "serve" ]]; then
    shift
    exec python -m mkdocs serve "$@"
fi
exec python -m mkdocs build --strict "$@"
