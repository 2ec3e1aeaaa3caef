#!/usr/bin/env bash
# Refresh the hashed locks of the development / CI environments from pyproject.toml.
#
#   bash scripts/lock.sh            # every lock: requirements/{pip,dev,ray}.lock
#   bash scripts/lock.sh dev        # one of them (pip, dev, ray)
#
# Tool: pip-tools' pip-compile (in a throwaway venv under .venv-lock/), which resolves with
# pip itself, so it sees the same indexes, find-links and constraints as the installs that
# use the locks (uv does not look at this machine's local torch wheel). Every pin carries
# its sha256 hashes; scripts/test.sh installs with `pip install --require-hashes`. Extras
# stay on the pins (--no-strip-extras): hash-checking mode needs `typepy[datetime]==…`
# where a dependency asks for that extra.
#   dev.lock: the dev extra (tests, types, docs, benchmark, MuJoCo), no Ray, so it has
#             the Gymnasium a plain `pip install hsv_gym` gets;
#   ray.lock: the ray and test extras (RLlib pins gymnasium==1.2.2), for tests/test_ray.py;
#   pip.lock: pip itself, installed first into each venv (requirements/pip.in): the pip
#             that ships with Python 3.11 (23.2) mis-resolves a hashed pin with extras
#             (`typepy[datetime]==…` beside a plain `typepy` requirement).
# torch is resolved against requirements/torch.txt and left out of both locks (installed
# first, by TORCH_SPEC); its dependencies are in them. The build requirements of the
# package (setuptools, wheel) are locked too (--all-build-deps): the editable install runs
# without build isolation, from locked tools. After a refresh, run bash scripts/test.sh
# (HSV_GYM_FORCE_INSTALL=1) and commit the locks with the result.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PIP_TOOLS_SPEC="${PIP_TOOLS_SPEC:-pip-tools==7.7.0}"
venv="$ROOT/.venv-lock"
if [[ ! -x "$venv/bin/pip-compile" ]]; then
    "${PYTHON:-python3}" -m venv "$venv"
    "$venv/bin/python" -m pip install -q "$PIP_TOOLS_SPEC" 2>&1 | grep -v "is ignored: it is neither" >&2 || true
fi

compile() {  # compile NAME EXTRA...
    local name="$1"; shift
    local extras=()
    for e in "$@"; do extras+=(--extra "$e"); done
    echo "[hsv_gym lock] resolving requirements/$name.lock (extras: $*)" >&2
    CUSTOM_COMPILE_COMMAND="bash scripts/lock.sh" "$venv/bin/pip-compile" --quiet \
        --generate-hashes --all-build-deps --no-strip-extras --unsafe-package torch \
        --no-emit-index-url --no-emit-find-links --constraint requirements/torch.txt \
        "${extras[@]}" --output-file "requirements/$name.lock" pyproject.toml \
        2> >(grep -v -e "is ignored: it is neither" -e "Deprecat" -e "license" -e "License" \
                     -e '^ *\*\+$' -e '^!!$' -e '^$' >&2)
}

targets=("${@:-pip dev ray}")
for t in ${targets[*]}; do
    case "$t" in
        pip)
            echo "[hsv_gym lock] resolving requirements/pip.lock (requirements/pip.in)" >&2
            CUSTOM_COMPILE_COMMAND="bash scripts/lock.sh pip" "$venv/bin/pip-compile" \
                --quiet --generate-hashes --allow-unsafe --no-strip-extras --no-emit-index-url \
                --no-emit-find-links --output-file requirements/pip.lock requirements/pip.in \
                2> >(grep -v -e "is ignored: it is neither" >&2) ;;
        dev) compile dev dev ;;
        ray) compile ray ray test ;;
        *) echo "scripts/lock.sh: unknown lock '$t' (allowed: pip, dev, ray)" >&2; exit 2 ;;
    esac
done
