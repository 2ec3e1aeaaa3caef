#!/usr/bin/env bash
# Set up the development environment (idempotent) and run the test suite.
#
#   bash scripts/test.sh            # fast suite (pyproject addopts: -m 'not slow')
#   bash scripts/test.sh -m slow -s # extra pytest arguments are passed through
#
# Steps: create .venv (python3 -m venv) if missing; install torch first when it is not
# importable (a bare `torch` requirement would pull a multi-GB CUDA build; the pinned
# CPU wheel is preferred); `pip install -e '.[dev]'`; run pytest, then mypy (settings in
# pyproject.toml [tool.mypy]; incremental cache .mypy_cache). The install is skipped
# while the stamp .venv/.installed is newer than pyproject.toml and the venv imports
# this checkout's hsv_gym. Environment: PYTHON (interpreter for the venv, default
# python3), TORCH_SPEC (default torch==2.13.0), HSV_GYM_FORCE_INSTALL=1 (reinstall).
#
# scripts/demo.sh sources this file for hsv_gym_setup only (tests run when executed).
set -euo pipefail

HSV_GYM_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

hsv_gym_log() { printf '[hsv_gym setup] %s\n' "$*" >&2; }

# pip, with the harmless "Location 'file:///...' is ignored" notices of local mirrors
# filtered out of its output (errors are kept).
hsv_gym_pip() {
    local log rc=0
    log="$(mktemp)"
    python -m pip "$@" >"$log" 2>&1 || rc=$?
    grep -v "is ignored: it is neither a file nor a directory" "$log" >&2 || true
    rm -f "$log"
    return "$rc"
}

hsv_gym_setup() {
    cd "$HSV_GYM_ROOT"
    local venv="$HSV_GYM_ROOT/.venv" stamp="$HSV_GYM_ROOT/.venv/.installed"
    local py="${PYTHON:-python3}"
    if [[ ! -x "$venv/bin/python" ]]; then
        command -v "$py" >/dev/null || { hsv_gym_log "error: $py not found"; return 1; }
        "$py" -c 'import sys; sys.exit(sys.version_info < (3, 11))' || {
            hsv_gym_log "error: Python >= 3.11 required ($py is $("$py" --version 2>&1))"
            return 1; }
        hsv_gym_log "creating $venv with $("$py" --version 2>&1)"
        "$py" -m venv "$venv" || {
            hsv_gym_log "error: '$py -m venv' failed (on Debian/Ubuntu: apt-get install python3-venv)"
            return 1; }
        rm -f "$stamp"
    fi
    # shellcheck disable=SC1091
    source "$venv/bin/activate"

    local need_install=1
    if [[ -z "${HSV_GYM_FORCE_INSTALL:-}" && -f "$stamp" && "$stamp" -nt pyproject.toml ]] &&
        python - "$HSV_GYM_ROOT" <<'PY' 2>/dev/null
import pathlib, sys
import hsv_gym
root = pathlib.Path(sys.argv[1]).resolve()
sys.exit(0 if root in pathlib.Path(hsv_gym.__file__).resolve().parents else 1)
PY
    then
        need_install=0
    fi
    if [[ "$need_install" == 1 ]]; then
        if ! python -c 'import torch' >/dev/null 2>&1; then
            local spec="${TORCH_SPEC:-torch==2.13.0}"
            hsv_gym_log "installing $spec (CPU wheel) before the package"
            hsv_gym_pip install -q "$spec"
        fi
        hsv_gym_log "installing hsv_gym in editable mode with the dev extra"
        hsv_gym_pip install -q -e '.[dev]'
        touch "$stamp"
    fi
}

hsv_gym_test() {
    hsv_gym_setup
    local rc=0
    python -m pytest -q "$@" || rc=$?
    if [[ "$rc" == 5 ]]; then
        echo "scripts/test.sh: error: pytest collected no tests (exit code 5)" >&2
        return 1
    fi
    local mypy_rc=0
    python -m mypy || mypy_rc=$?
    if [[ "$mypy_rc" != 0 ]]; then
        echo "scripts/test.sh: error: mypy found type errors (exit code $mypy_rc)" >&2
        [[ "$rc" != 0 ]] || rc="$mypy_rc"
    fi
    return "$rc"
}

if [[ "${BASH_SOURCE[0]}" == "$0" ]]; then
    hsv_gym_test "$@"
fi
