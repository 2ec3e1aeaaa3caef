#!/usr/bin/env bash
# Set up the development environment (idempotent) and run the test suite.
#
#   bash scripts/test.sh            # fast suite (pyproject addopts: -m 'not slow'), mypy,
#                                   # the layer contract (lint-imports), then the Ray
#                                   # tests in their own environment
#   bash scripts/test.sh -m slow -s # extra pytest arguments go to the main pytest run
#
# Environments, each installed from a hashed lock (requirements/*.lock, refreshed by
# scripts/lock.sh), so a new release elsewhere cannot change what the tests run on:
#   .venv      requirements/dev.lock  the dev extra: tests, mypy, docs, benchmark, MuJoCo;
#                                     the Gymnasium a plain `pip install hsv_gym` gets
#   .venv-ray  requirements/ray.lock  the ray and test extras (RLlib pins gymnasium 1.2.2):
#                                     tests/test_ray.py, with Ray required
# Setup of one: create the venv (python3 -m venv) if missing; install the locked pip
# (requirements/pip.lock: Python 3.11's own pip mis-resolves hashed pins with extras);
# install torch first when it is not importable (a bare `torch` requirement would pull a
# multi-GB CUDA build; the CPU wheel is preferred; torch is not in the locks, its
# dependencies are); `pip install
# --require-hashes -r <lock>`; `pip install --no-deps --no-build-isolation -e .` (the
# build tools come from the lock too). Skipped while the stamp <venv>/.installed is newer
# than pyproject.toml and the lock and the venv imports this checkout's hsv_gym.
# Both pytest runs share one temporary ROM cache (removed at the end), so the Ray run
# reuses the test ROM the main run built.
# Environment: PYTHON (interpreter for the venvs, default python3), TORCH_SPEC (default
# torch==2.13.0), HSV_GYM_FORCE_INSTALL=1 (reinstall), HSV_GYM_SKIP_RAY=1 (no Ray step).
#
# scripts/demo.sh and scripts/docs.sh source this file for hsv_gym_setup only (tests run
# when it is executed). scripts/test-latest.sh runs the suite on the newest releases the
# ranges in pyproject.toml allow instead of the locks.
set -euo pipefail

HSV_GYM_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

hsv_gym_log() { printf '[hsv_gym setup] %s\n' "$*" >&2; }

# pip, quiet on success: its output (with a build backend's warnings, e.g. setuptools'
# notes on the data folders, which it ships as package data) is printed only when it
# fails, without the harmless "Location 'file:///...' is ignored" notices of local mirrors.
hsv_gym_pip() {
    local log rc=0
    log="$(mktemp)"
    python -m pip "$@" >"$log" 2>&1 || rc=$?
    if [[ "$rc" != 0 ]]; then
        grep -v "is ignored: it is neither a file nor a directory" "$log" >&2 || true
        hsv_gym_log "error: pip $* failed (exit code $rc)"
    fi
    rm -f "$log"
    return "$rc"
}

# hsv_gym_setup [dev|ray|latest|latest-ray]: create (if needed), update and activate one
# environment. dev (default): .venv from requirements/dev.lock; ray: .venv-ray from
# requirements/ray.lock; latest, latest-ray: .venv-latest, .venv-latest-ray with the newest
# releases pyproject.toml allows for the dev extra, the ray and test extras (no lock;
# upgraded on every call; scripts/test-latest.sh).
hsv_gym_setup() {
    cd "$HSV_GYM_ROOT"
    local kind="${1:-dev}" venv lock="" extras=""
    case "$kind" in
        dev) venv="$HSV_GYM_ROOT/.venv"; lock="requirements/dev.lock" ;;
        ray) venv="$HSV_GYM_ROOT/.venv-ray"; lock="requirements/ray.lock" ;;
        latest) venv="$HSV_GYM_ROOT/.venv-latest"; extras="dev" ;;
        latest-ray) venv="$HSV_GYM_ROOT/.venv-latest-ray"; extras="ray,test" ;;
        *) hsv_gym_log "error: unknown environment '$kind' (allowed: dev, ray, latest, latest-ray)"
           return 2 ;;
    esac
    if [[ -n "$lock" && ! -f "$lock" ]]; then
        hsv_gym_log "error: $lock is missing (bash scripts/lock.sh writes it)"
        return 1
    fi
    local stamp="$venv/.installed"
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
    # the latest kinds upgrade once per shell (scripts/test-latest.sh sets them up twice)
    local done_var="HSV_GYM_UPGRADED_${kind//-/_}"
    if [[ -z "$lock" && -n "${!done_var:-}" ]]; then
        need_install=0
    elif [[ -n "$lock" && -z "${HSV_GYM_FORCE_INSTALL:-}" && -f "$stamp" &&
          "$stamp" -nt pyproject.toml && "$stamp" -nt "$lock" ]] &&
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
        if [[ -n "$lock" ]]; then
            hsv_gym_log "installing the locked pip (requirements/pip.lock)"
            hsv_gym_pip install -q --require-hashes -r requirements/pip.lock
        else
            hsv_gym_pip install -q --upgrade pip
        fi
        if ! python -c 'import torch' >/dev/null 2>&1; then
            local spec="${TORCH_SPEC:-torch==2.13.0}"
            hsv_gym_log "installing $spec (CPU wheel) before the package"
            hsv_gym_pip install -q "$spec"
        fi
        if [[ -z "$lock" ]]; then
            hsv_gym_log "installing hsv_gym with the newest allowed releases of [$extras]"
            hsv_gym_pip install -q --upgrade --upgrade-strategy eager -e ".[$extras]"
        else
            hsv_gym_log "installing the locked dependencies ($lock, hash-checked)"
            hsv_gym_pip install -q --require-hashes -r "$lock"
            hsv_gym_log "installing hsv_gym in editable mode"
            hsv_gym_pip install -q --no-deps --no-build-isolation -e .
        fi
        touch "$stamp"
        [[ -n "$lock" ]] || printf -v "$done_var" 1
    fi
}

# hsv_gym_pytest ARGS...: pytest, with "no tests collected" (exit code 5) a failure
hsv_gym_pytest() {
    local rc=0
    python -m pytest -q "$@" || rc=$?
    if [[ "$rc" == 5 ]]; then
        echo "scripts/test.sh: error: pytest collected no tests (exit code 5)" >&2
        return 1
    fi
    return "$rc"
}

# hsv_gym_test dev|latest PYTEST_ARGS...: the main suite, mypy and lint-imports in that
# environment, then (unless HSV_GYM_SKIP_RAY=1) tests/test_ray.py in the matching Ray
# environment (ray, latest-ray).
hsv_gym_test() {
    local kind="$1"; shift
    local cache
    cache="$(mktemp -d "${TMPDIR:-/tmp}/hsv_gym_test_cache_XXXXXX")"
    # shellcheck disable=SC2064
    trap "rm -rf '$cache'" EXIT
    export HSV_GYM_CACHE="$cache" HSV_GYM_TEST_KEEP_CACHE=1
    hsv_gym_setup "$kind"
    local rc=0
    hsv_gym_pytest "$@" || rc=$?
    local mypy_rc=0
    python -m mypy || mypy_rc=$?
    if [[ "$mypy_rc" != 0 ]]; then
        echo "scripts/test.sh: error: mypy found type errors (exit code $mypy_rc)" >&2
        [[ "$rc" != 0 ]] || rc="$mypy_rc"
    fi
    # the layer contract ([tool.importlinter] in pyproject.toml; docs/development/index.md)
    local lint_rc=0
    lint-imports --no-cache || lint_rc=$?
    if [[ "$lint_rc" != 0 ]]; then
        echo "scripts/test.sh: error: lint-imports found a broken layer contract (exit code $lint_rc)" >&2
        [[ "$rc" != 0 ]] || rc="$lint_rc"
    fi
    if [[ -z "${HSV_GYM_SKIP_RAY:-}" ]]; then
        deactivate
        if [[ "$kind" == dev ]]; then hsv_gym_setup ray; else hsv_gym_setup latest-ray; fi
        local ray_rc=0
        HSV_GYM_REQUIRE_RAY=1 hsv_gym_pytest tests/test_ray.py || ray_rc=$?
        if [[ "$ray_rc" != 0 ]]; then
            echo "scripts/test.sh: error: the Ray tests failed (exit code $ray_rc)" >&2
            [[ "$rc" != 0 ]] || rc="$ray_rc"
        fi
    fi
    return "$rc"
}

if [[ "${BASH_SOURCE[0]}" == "$0" ]]; then
    hsv_gym_test dev "$@"
fi
